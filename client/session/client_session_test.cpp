// The client's session without a socket: which blocks a RENDER gives a rank,
// the PILOT / MINIMA step of the adaptive methods, time limits and the scene
// arriving as messages.
#include "client/session/client_session.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "core/adaptive/adaptive.h"
#include "core/protocol/scene_codec.h"
#include "tests/support/test_render.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

using protocol::Code;
using protocol::Message;

// A lit floor with a sphere on it: light and shadow, so adaptive pixels differ.
Scene tiny_scene() {
  Scene s;
  const uint32_t grey = test::add_material(s, test::diffuse_material({0.6f, 0.6f, 0.6f}));
  const uint32_t red = test::add_material(s, test::diffuse_material({0.8f, 0.2f, 0.2f}));
  test::add_floor(s, 0, 0, 3, 0, grey);
  test::add_icosphere(s, {0, 0, 0.5f}, 0.5f, 1, false, red);
  s.lights.push_back(PointLight{"lamp", {1, -1, 3}, {8, 8, 8}});
  return s;
}

// 20 x 12 in blocks of 8: 3 x 2 = 6 blocks, the last column clipped.
RenderParams tiny_params(uint32_t spp = 2) {
  RenderParams p;
  p.width = 20;
  p.height = 12;
  p.block_width = p.block_height = 8;
  p.algorithm = Algorithm::kPathTracing;
  p.bounces = 2;
  p.spp = spp;
  p.seed = 7;
  p.camera = CameraView{{0, -4, 2}, {0, 0, 0.4f}, {0, 0, 1}, 40};
  return p;
}

// Everything a frame sent, in order.
struct Recorded {
  std::vector<std::string> events;  // "pilot 3", "block 3", "done"
  std::map<uint32_t, protocol::BlockResult> blocks;
  std::vector<uint32_t> block_order;
  std::vector<double> metrics;
  uint32_t dones = 0;

  FrameSink sink() {
    FrameSink s;
    s.block = [this](protocol::BlockResult r) {
      events.push_back("block " + std::to_string(r.block));
      block_order.push_back(r.block);
      blocks[r.block] = std::move(r);
    };
    s.pilot = [this](const protocol::PilotResult& p) {
      events.push_back("pilot " + std::to_string(p.block));
      if (metrics.size() <= p.block) metrics.resize(p.block + 1, 0.0);
      metrics[p.block] = p.metric;
    };
    s.done = [this](uint32_t) {
      events.push_back("done");
      ++dones;
    };
    return s;
  }
};

class ClientSessionTest : public ::testing::Test {
 protected:
  EmbreeDevice device;
  ClientSession session{device, tiny_scene(), test::init_info(tiny_params())};
};

TEST_F(ClientSessionTest, RankBlocksAreTheBlocksOfTheRank) {
  const BlockGrid grid(20, 12, 8, 8);
  EXPECT_EQ(rank_blocks(grid, 4, 1), (std::vector<uint32_t>{1, 5}));
  EXPECT_EQ(rank_blocks(grid, 1, 0), (std::vector<uint32_t>{0, 1, 2, 3, 4, 5}));
  EXPECT_TRUE(rank_blocks(grid, 8, 7).empty());
  EXPECT_EQ(rank_blocks(grid, 0xffffffffu, 5), (std::vector<uint32_t>{5})) << "no wrap-around";
}

TEST_F(ClientSessionTest, AFixedFrameSplitOverRanksIsTheOneRankFrameBitForBit) {
  const RenderParams p = tiny_params();
  const FrameImage one = test::render_frame(session, p);
  const BlockGrid grid = block_grid(p);
  for (uint32_t n : {2u, 3u, 4u, 7u}) {
    std::map<uint32_t, int> times;
    FrameImage image(p.width, p.height);
    for (uint32_t rank = 0; rank < n; ++rank) {
      Recorded r;
      uint32_t packets = 0;
      FrameHooks hooks;
      hooks.between_packets = [&] { ++packets; };
      FrameRun run = session.start({5, n, rank, p}, r.sink(), hooks);
      EXPECT_FALSE(run.wants(protocol::make_render({5, n, (rank + 1) % n, p})))
          << "a fixed frame leaves a RENDER of its frame for later";
      run.run_to_end();
      EXPECT_EQ(r.dones, 1u);
      EXPECT_EQ(r.events.back(), "done");
      EXPECT_EQ(r.block_order, rank_blocks(grid, n, rank));
      EXPECT_EQ(packets > 0, !r.blocks.empty()) << "the heartbeat runs between packets";
      for (auto& [b, result] : r.blocks) {
        EXPECT_EQ(b % n, rank);
        EXPECT_EQ(result.frame, 5u);
        ++times[b];
        image.set_block(grid.block(b), BlockRadiance{result.rgb, result.samples});
      }
    }
    ASSERT_EQ(times.size(), grid.block_count()) << n << " ranks";
    for (const auto& [b, count] : times) EXPECT_EQ(count, 1) << "block " << b;
    EXPECT_EQ(image.rgb(), one.rgb()) << n << " ranks";
    EXPECT_EQ(image.samples(), one.samples()) << n << " ranks";
  }
  EXPECT_EQ(one.samples(), std::vector<uint32_t>(20 * 12, p.spp));
}

TEST_F(ClientSessionTest, TheMessageSinkSendsWhatTheProtocolReadsBack) {
  const RenderParams p = tiny_params();
  std::vector<Message> sent;
  FrameRun run =
      session.start({3, 2, 1, p}, message_sink([&](const Message& m) { sent.push_back(m); }));
  run.run_to_end();
  ASSERT_EQ(sent.size(), 4u);  // blocks 1, 3, 5, then DONE
  const BlockGrid grid = block_grid(p);
  for (size_t i = 0; i < 3; ++i) {
    const protocol::BlockResult block = protocol::parse_block(sent[i], grid);
    EXPECT_EQ(block.frame, 3u);
    EXPECT_EQ(block.block, 2 * i + 1);
  }
  EXPECT_EQ(protocol::parse_done(sent[3]), 3u);
}

// snr and contrast send every block's PILOT before any block and then wait
// for the frame's minima; the blocks come only after MINIMA.
TEST_F(ClientSessionTest, SnrAndContrastSendPilotsThenWaitForMinima) {
  for (PilotMethod method : {PilotMethod::kSnr, PilotMethod::kContrast}) {
    RenderParams p = tiny_params(32);
    p.pilot = method;
    const BlockGrid grid = block_grid(p);
    Recorded r;
    FrameRun run = session.start({9, 2, 0, p}, r.sink());
    FrameRun::Status status;
    do {
      status = run.step();
    } while (status == FrameRun::Status::kWorking);
    ASSERT_EQ(status, FrameRun::Status::kAwaitingMinima) << pilot_method_name(method);
    EXPECT_EQ(r.events, (std::vector<std::string>{"pilot 0", "pilot 2", "pilot 4"}));
    // Waiting renders nothing more.
    EXPECT_EQ(run.step(), FrameRun::Status::kAwaitingMinima);
    EXPECT_EQ(r.events.size(), 3u);

    std::vector<double> metrics(grid.block_count(), 1.0);
    for (uint32_t b : {0u, 2u, 4u}) metrics[b] = r.metrics[b];
    const protocol::Minima minima{9, block_minima(metrics, p.spp)};
    EXPECT_FALSE(run.wants(protocol::make_minima({8, minima.per_block}))) << "another frame's";
    ASSERT_TRUE(run.wants(protocol::make_minima(minima)));
    run.take(protocol::make_minima(minima));
    EXPECT_FALSE(run.awaiting_minima());
    while (run.step() != FrameRun::Status::kFinished) {
    }
    run.finish();
    ASSERT_EQ(r.blocks.size(), 3u);
    EXPECT_EQ(r.events.back(), "done");
    EXPECT_EQ(r.dones, 1u);
    bool fewer = false;
    for (const auto& [b, result] : r.blocks) {
      for (uint32_t n : result.samples) {
        EXPECT_GE(n, stop_minimum(minima.per_block[b], p.spp));
        EXPECT_LE(n, p.spp);
        fewer = fewer || n < p.spp;
      }
    }
    EXPECT_TRUE(fewer) << "some pixel stops early";
    EXPECT_GT(run.stop_checks(), 0u);
  }
}

TEST_F(ClientSessionTest, IntervalAndHalfBufferNeedNoMinima) {
  for (PilotMethod method : {PilotMethod::kInterval, PilotMethod::kHalfBuffer}) {
    RenderParams p = tiny_params(32);
    p.pilot = method;
    Recorded r;
    FrameRun run = session.start({1, 3, 2, p}, r.sink());
    FrameRun::Status status;
    while ((status = run.step()) != FrameRun::Status::kFinished) {
      ASSERT_EQ(status, FrameRun::Status::kWorking) << pilot_method_name(method);
    }
    run.finish();
    // Blocks go as they converge, in any order; no PILOT.
    std::vector<std::string> events = r.events;
    std::sort(events.begin(), events.end());
    EXPECT_EQ(events, (std::vector<std::string>{"block 2", "block 5", "done"}))
        << pilot_method_name(method);
    EXPECT_EQ(r.events.back(), "done");
    EXPECT_GT(run.rounds(), 1u);
  }
}

// A RENDER of the same frame with another rank joins a frame in rounds (the
// blocks of a lost client); each RENDER is answered by a DONE.
TEST_F(ClientSessionTest, ARenderOfTheSameFrameJoinsAFrameInRounds) {
  RenderParams p = tiny_params(16);
  p.pilot = PilotMethod::kInterval;
  Recorded r;
  FrameRun run = session.start({4, 3, 0, p}, r.sink());
  EXPECT_FALSE(run.wants(protocol::make_render({5, 3, 1, p}))) << "a newer frame's";
  const Message lost = protocol::make_render({4, 3, 1, p});
  ASSERT_TRUE(run.wants(lost));
  run.take(lost);
  run.run_to_end();
  std::vector<uint32_t> sent = r.block_order;
  std::sort(sent.begin(), sent.end());
  EXPECT_EQ(sent, (std::vector<uint32_t>{0, 1, 3, 4}));
  EXPECT_EQ(r.dones, 2u);
}

// Under a time limit the frame ends when the injected clock says so, and
// still sends every block of the rank, with the samples each pixel has.
TEST_F(ClientSessionTest, ATimeLimitStillSendsEveryBlockOfTheRank) {
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kSnr}) {
    RenderParams p = tiny_params(256);
    p.pilot = method;
    p.time_limit = 60.0;  // never reached: the predicate decides
    const BlockGrid grid = block_grid(p);
    Recorded r;
    int asked = 0;
    FrameHooks hooks;
    hooks.out_of_time = [&] { return ++asked > 40; };
    FrameRun run = session.start({2, 2, 1, p}, r.sink(), hooks);
    FrameRun::Status status;
    while ((status = run.step()) == FrameRun::Status::kWorking) {
    }
    // Out of time before the minima came (snr) or before the spp were reached.
    EXPECT_GT(asked, 40) << pilot_method_name(method);
    run.finish();
    EXPECT_EQ(r.dones, 1u);
    EXPECT_EQ(r.events.back(), "done");
    ASSERT_EQ(r.blocks.size(), 3u) << pilot_method_name(method);
    uint64_t samples = 0;
    for (uint32_t b : {1u, 3u, 5u}) {
      ASSERT_EQ(r.blocks.count(b), 1u) << "block " << b;
      const protocol::BlockResult& result = r.blocks.at(b);
      EXPECT_EQ(result.samples.size(), grid.block(b).pixel_count());
      for (uint32_t n : result.samples) samples += n;
    }
    EXPECT_GT(samples, 0u);
    EXPECT_LT(samples, uint64_t{p.spp} * (8 * 8 + 8 * 4 + 4 * 4)) << "the limit cut it short";
  }
}

// Without a time limit the predicate is not asked: a frame runs to its end.
TEST_F(ClientSessionTest, WithoutATimeLimitTheClockIsNotAsked) {
  RenderParams p = tiny_params(16);
  p.pilot = PilotMethod::kInterval;
  Recorded r;
  FrameHooks hooks;
  hooks.out_of_time = [] { return true; };
  FrameRun run = session.start({0, 1, 0, p}, r.sink(), hooks);
  run.run_to_end();
  ASSERT_EQ(r.blocks.size(), 6u);
  for (const auto& [b, result] : r.blocks)
    for (uint32_t n : result.samples) EXPECT_GE(n, pilot_samples(p.spp));
}

// The scene as a client receives it: every scene message answered OK, INIT
// builds it; a RENDER before INIT is refused with 503.
TEST(ClientSession, TheSceneArrivesAsMessages) {
  EmbreeDevice device;
  ClientSession session(device);
  const RenderParams p = tiny_params();
  try {
    session.start({0, 1, 0, p}, {});
    FAIL() << "RENDER before INIT was accepted";
  } catch (const protocol::ProtocolError& e) {
    EXPECT_EQ(e.reply(), Code::kBadSequence);
    EXPECT_NE(std::string(e.what()).find("before the scene's INIT"), std::string::npos);
  }
  const EncodedScene encoded = encode_scene(tiny_scene());
  EXPECT_EQ(session.handle(protocol::make_scene(encoded.id)), protocol::make_ok());
  for (const Message& m : encoded.messages) {
    const std::optional<Message> reply = session.handle(m);
    ASSERT_TRUE(reply);
    EXPECT_EQ(reply->code, Code::kOk);
  }
  EXPECT_FALSE(session.has_scene());
  EXPECT_FALSE(session.handle(protocol::make_minima({0, {1}}))) << "a stale MINIMA";
  ASSERT_TRUE(session.handle(protocol::make_init(p)));
  ASSERT_TRUE(session.has_scene());
  EXPECT_EQ(session.init(), test::init_info(p));
  EXPECT_THROW(session.handle(protocol::make_error(Code::kError, "boom")), std::runtime_error);
  // What was received renders as the scene itself does in this process.
  EXPECT_EQ(test::render_frame(session, p).rgb(), test::render_locally(tiny_scene(), p).rgb());
}

// INIT's sizes are the ones to prepare for; a RENDER's govern its frame
// (docs/protocol.md): a RENDER of another size is not refused, it is
// rendered at its own size.
TEST_F(ClientSessionTest, ARenderOfAnotherSizeThanInitIsRenderedAtItsOwnSize) {
  RenderParams p = tiny_params();
  p.width = 9;
  p.height = 5;
  p.block_width = p.block_height = 4;  // 3 x 2 blocks of 4x4, 1x4, 4x1 and 1x1
  ASSERT_NE(session.init().width, p.width);
  Recorded r;
  FrameRun run = session.start({0, 1, 0, p}, r.sink());
  EXPECT_EQ(run.grid().block_count(), 6u);
  run.run_to_end();
  ASSERT_EQ(r.blocks.size(), 6u);
  const BlockGrid grid = block_grid(p);
  uint64_t pixels = 0;
  for (const auto& [b, result] : r.blocks) {
    EXPECT_EQ(result.samples.size(), grid.block(b).pixel_count());
    pixels += result.samples.size();
  }
  EXPECT_EQ(pixels, 9u * 5u);
}

}  // namespace
}  // namespace dtracer
