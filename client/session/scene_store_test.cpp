// The client's scenes by id: a reconnect, a server restart or a client
// restart with the same scene ships only its id; what the disk holds is used
// only once it decodes to exactly its id.
#include "client/session/scene_store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "client/session/client_session.h"
#include "core/protocol/scene_codec.h"
#include "tests/support/test_render.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;
using protocol::Code;
using protocol::Message;

Scene lit_floor(float grey) {
  Scene s;
  const uint32_t m = test::add_material(s, test::diffuse_material({grey, grey, grey}));
  test::add_floor(s, 0, 0, 3, 0, m);
  test::add_icosphere(s, {0, 0, 0.5f}, 0.5f, 1, false, m);
  s.lights.push_back(PointLight{"lamp", {1, -1, 3}, {8, 8, 8}});
  return s;
}

RenderParams frame() {
  RenderParams p;
  p.width = 16;
  p.height = 8;
  p.block_width = p.block_height = 8;
  p.algorithm = Algorithm::kPathTracing;
  p.spp = 2;
  p.camera = CameraView{{0, -4, 2}, {0, 0, 0.4f}, {0, 0, 1}, 40};
  return p;
}

// A fresh directory, removed with the fixture.
class SceneStoreTest : public ::testing::Test {
 protected:
  SceneStoreTest()
      : dir_(fs::temp_directory_path() /
             ("dtracer_scene_store_" + std::to_string(getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    fs::remove_all(dir_);
  }
  ~SceneStoreTest() override { fs::remove_all(dir_); }

  SceneStore store(uint64_t max_bytes = SceneStore::kDefaultMaxBytes) {
    return SceneStore(dir_, max_bytes, [this](const std::string& text) { notes_ += text + "\n"; });
  }

  // SCENE, then (if answered OK) every message, then INIT, as a server
  // sends them. Returns SCENE's answer.
  Message serve(ClientSession& session, const Scene& scene, const std::string& announced = {}) {
    const EncodedScene encoded = encode_scene(scene);
    const Message answer =
        *session.handle(protocol::make_scene(announced.empty() ? encoded.id : announced));
    if (answer.code == Code::kOk) {
      for (const Message& m : encoded.messages) EXPECT_EQ(session.handle(m), protocol::make_ok());
    }
    EXPECT_EQ(session.handle(protocol::make_init(frame())), protocol::make_ok());
    return answer;
  }

  EmbreeDevice device_;
  fs::path dir_;
  std::string notes_;
};

TEST_F(SceneStoreTest, AReconnectWithTheSameSceneShipsOnlyItsId) {
  SceneStore memory;  // no directory: what --retry keeps across connections
  const Scene scene = lit_floor(0.6f);
  const std::string id = encode_scene(scene).id;
  {
    ClientSession first(device_, {}, &memory);
    EXPECT_EQ(serve(first, scene), protocol::make_ok());
    EXPECT_FALSE(first.scene_was_stored());
  }
  ClientSession again(device_, {}, &memory);
  EXPECT_EQ(serve(again, scene), protocol::make_have(id));
  EXPECT_TRUE(again.scene_was_stored());
  EXPECT_EQ(&again.trace(), &memory.in_memory(id)->trace) << "not even rebuilt";
  EXPECT_EQ(test::render_frame(again, frame()).rgb(), test::render_locally(scene, frame()).rgb());
  // Another scene is received, and replaces the one in memory.
  ClientSession other(device_, {}, &memory);
  EXPECT_EQ(serve(other, lit_floor(0.3f)), protocol::make_ok());
  EXPECT_EQ(memory.in_memory(id), nullptr);
  EXPECT_FALSE(memory.records());
}

TEST_F(SceneStoreTest, ARestartedClientFindsTheSceneOnDisk) {
  const Scene scene = lit_floor(0.6f);
  const EncodedScene encoded = encode_scene(scene);
  {
    SceneStore disk = store();
    ClientSession first(device_, {}, &disk);
    EXPECT_EQ(serve(first, scene), protocol::make_ok());
  }
  ASSERT_TRUE(fs::exists(dir_ / (encoded.id + ".scene")));
  EXPECT_EQ(fs::file_size(dir_ / (encoded.id + ".scene")), encoded.wire_bytes())
      << "the messages as they arrived";
  SceneStore restarted = store();  // a new process: nothing in memory
  ClientSession session(device_, {}, &restarted);
  EXPECT_EQ(serve(session, scene), protocol::make_have(encoded.id));
  EXPECT_TRUE(session.scene_was_stored());
  EXPECT_EQ(test::render_frame(session, frame()).rgb(), test::render_locally(scene, frame()).rgb());
  EXPECT_EQ(notes_, "");
}

void corrupt(const fs::path& file, const std::function<void(std::string&)>& edit) {
  std::stringstream bytes;
  bytes << std::ifstream(file, std::ios::binary).rdbuf();
  std::string text = bytes.str();
  edit(text);
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
}

// Truncated, a flipped byte in a payload, or another scene's file under this
// id: refused, removed, received again, and the new file is good.
TEST_F(SceneStoreTest, ACorruptCacheFileIsDetectedAndFetchedAgain) {
  const Scene scene = lit_floor(0.6f);
  const std::string id = encode_scene(scene).id;
  const fs::path file = dir_ / (id + ".scene");
  const std::vector<std::pair<const char*, std::function<void(std::string&)>>> damages = {
      {"truncated", [](std::string& b) { b.resize(b.size() - 7); }},
      {"a flipped byte", [](std::string& b) { b[b.size() - 3] ^= 0x10; }},
      {"another scene", [](std::string& b) {
         std::string other;
         for (const Message& m : encode_scene(lit_floor(0.3f)).messages)
           other += protocol::format(m);
         b = other;
       }}};
  {
    SceneStore disk = store();
    ClientSession first(device_, {}, &disk);
    serve(first, scene);
  }
  for (const auto& [what, damage] : damages) {
    corrupt(file, damage);
    notes_.clear();
    SceneStore restarted = store();
    ClientSession session(device_, {}, &restarted);
    EXPECT_EQ(serve(session, scene), protocol::make_ok()) << what;
    EXPECT_NE(notes_.find("is not scene " + id), std::string::npos) << what << ": " << notes_;
    EXPECT_NE(notes_.find("removed it, receiving the scene"), std::string::npos) << notes_;
    EXPECT_EQ(test::render_frame(session, frame()).rgb(),
              test::render_locally(scene, frame()).rgb())
        << what;
    SceneStore next = store();
    EXPECT_TRUE(next.from_disk(id, {})) << what << ": the file was written again";
  }
}

// A scene whose messages do not hash to the id SCENE announced is refused at
// INIT and kept nowhere.
TEST_F(SceneStoreTest, AMismatchedIdIsRefusedAndNotKept) {
  SceneStore disk = store();
  ClientSession session(device_, {}, &disk);
  const std::string claimed = encode_scene(lit_floor(0.3f)).id;
  try {
    serve(session, lit_floor(0.6f), claimed);
    FAIL() << "a scene with another id was accepted";
  } catch (const protocol::ProtocolError& e) {
    EXPECT_EQ(e.reply(), Code::kBadPayload);
    EXPECT_NE(std::string(e.what()).find("not " + claimed + " as SCENE announced"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(disk.in_memory(claimed), nullptr);
  EXPECT_FALSE(fs::exists(dir_ / (claimed + ".scene")));
}

TEST_F(SceneStoreTest, TheDirectoryStaysWithinItsSize) {
  std::vector<EncodedScene> scenes;
  for (float grey : {0.2f, 0.4f, 0.6f}) scenes.push_back(encode_scene(lit_floor(grey)));
  const uint64_t one = scenes[0].wire_bytes();
  SceneStore disk = store(one * 2 + one / 2);  // room for two
  for (const EncodedScene& e : scenes) {
    ClientSession session(device_, {}, &disk);
    serve(session, decode_scene_recording([&] {
                     std::string bytes;
                     for (const Message& m : e.messages) bytes += protocol::format(m);
                     return bytes;
                   }())
                       .scene);
  }
  EXPECT_FALSE(fs::exists(dir_ / (scenes[0].id + ".scene"))) << "the least recently used goes";
  EXPECT_TRUE(fs::exists(dir_ / (scenes[1].id + ".scene")));
  EXPECT_TRUE(fs::exists(dir_ / (scenes[2].id + ".scene")));
  SceneStore tiny = store(one / 2);
  ClientSession session(device_, {}, &tiny);
  serve(session, lit_floor(0.9f));
  EXPECT_NE(notes_.find("is larger than the cache"), std::string::npos) << notes_;
}

TEST_F(SceneStoreTest, SceneMessagesOutOfTheirPlaceAreRefused) {
  const EncodedScene encoded = encode_scene(lit_floor(0.6f));
  const auto expect_503 = [](const std::function<void()>& action, const std::string& needle) {
    try {
      action();
      ADD_FAILURE() << "accepted; expected \"" << needle << "\"";
    } catch (const protocol::ProtocolError& e) {
      EXPECT_EQ(e.reply(), Code::kBadSequence);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  {
    ClientSession session(device_);
    expect_503([&] { session.handle(encoded.messages[0]); }, "VERTICES before SCENE");
    expect_503([&] { session.handle(protocol::make_init(frame())); }, "INIT before SCENE");
    session.handle(protocol::make_scene(encoded.id));
    expect_503([&] { session.handle(protocol::make_scene(encoded.id)); }, "another SCENE");
  }
  SceneStore memory;
  ClientSession first(device_, {}, &memory);
  serve(first, lit_floor(0.6f));
  ClientSession second(device_, {}, &memory);
  ASSERT_EQ(second.handle(protocol::make_scene(encoded.id)), protocol::make_have(encoded.id));
  expect_503([&] { second.handle(encoded.messages[0]); }, "after HAVE");
}

}  // namespace
}  // namespace dtracer
