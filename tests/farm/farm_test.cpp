// The farm end to end on loopback: a RenderServer in this process, clients
// on threads speaking real TCP, frames compared bit for bit.
#include <gtest/gtest.h>

#include <thread>

#include "client/net/render_client.h"
#include "core/adaptive/adaptive.h"
#include "core/loader/scene_loader.h"
#include "core/protocol/protocol.h"
#include "core/render/render.h"
#include "server/farm/render_server.h"
#include "tests/support/raw_peer.h"
#include "tests/support/test_render.h"

namespace dtracer {
namespace {

using namespace std::chrono_literals;

Scene whitted_scene() { return test::load_repo_scene("whitted"); }

RenderParams small_frame(const Scene& scene) {
  RenderParams p;
  p.width = 80;
  p.height = 60;
  p.block_width = p.block_height = 16;  // 5 x 4 = 20 blocks: not divisible by 3
  p.depth = 3;
  p.spp = 2;
  p.seed = 42;
  p.camera = initial_camera(scene, p.width, p.height);
  return p;
}

using test::render_locally;

class ClientThreads {
 public:
  ClientThreads(uint16_t port, int count) {
    for (int i = 0; i < count; ++i) {
      threads_.emplace_back([port, this, i] {
        ClientOptions options;
        options.port = port;
        exit_codes_[i] = run_client(options, logs_[i]);
      });
    }
  }
  void join() {
    for (auto& t : threads_) t.join();
    threads_.clear();
  }
  ~ClientThreads() {
    if (!threads_.empty()) join();
  }
  int exit_code(int i) const { return exit_codes_[i]; }

 private:
  std::vector<std::thread> threads_;
  std::array<int, 8> exit_codes_{};
  std::array<std::ostringstream, 8> logs_;
};

FrameImage render_over_tcp(const Scene& scene, const RenderParams& p, int clients) {
  std::ostringstream log;
  std::optional<ClientThreads> threads;
  FrameImage image(1, 1);
  {
    ServerOptions options;
    options.init = p;
    RenderServer server(scene, options, log);
    threads.emplace(server.port(), clients);
    EXPECT_TRUE(server.wait_for_ready_clients(clients, 60s));
    image = server.render_frame(p);
  }  // QUIT: the clients return
  threads->join();
  for (int i = 0; i < clients; ++i) EXPECT_EQ(threads->exit_code(i), 0);
  return image;
}

// Adaptive frames too: each pixel's samples and stop depend on that pixel
// alone, and the eq. 4.4 minima on every block's pilot, gathered by the server.
TEST(Farm, AdaptiveFramesAreBitIdenticalForOneTwoAndThreeClients) {
  const Scene scene = whitted_scene();
  for (const PilotMethod method :
       {PilotMethod::kSnr, PilotMethod::kHalfBuffer, PilotMethod::kInterval}) {
    RenderParams p = small_frame(scene);
    p.algorithm = Algorithm::kPathTracing;
    p.spp = 32;
    p.pilot = method;
    const FrameImage one = render_over_tcp(scene, p, 1);
    for (int clients : {2, 3}) {
      const FrameImage more = render_over_tcp(scene, p, clients);
      EXPECT_EQ(more.rgb(), one.rgb()) << clients << " clients";
      EXPECT_EQ(more.samples(), one.samples()) << clients << " clients";
    }
    const auto [lo, hi] = std::minmax_element(one.samples().begin(), one.samples().end());
    // The black sky stops as early as any pixel may: twice the pilot.
    EXPECT_EQ(*lo, stop_minimum(pilot_samples(p.spp), p.spp));
    EXPECT_GT(*hi, *lo);
  }
}

TEST(Farm, TimeLimitedFrameCompletesWithHonestCounts) {
  const Scene scene = whitted_scene();
  RenderParams p = small_frame(scene);
  p.algorithm = Algorithm::kPathTracing;
  p.spp = 1u << 20;  // far more than 0.3 s allows
  p.time_limit = 0.3;
  const FrameImage image = render_over_tcp(scene, p, 2);
  for (uint32_t n : image.samples()) {
    EXPECT_GE(n, 1u);
    EXPECT_LT(n, p.spp);
  }
}

TEST(Farm, FrameIsBitIdenticalForOneTwoAndThreeClients) {
  const Scene scene = whitted_scene();
  const RenderParams p = small_frame(scene);
  const FrameImage local = render_locally(scene, p);
  for (int clients : {1, 2, 3}) {
    const FrameImage remote = render_over_tcp(scene, p, clients);
    EXPECT_EQ(remote.rgb(), local.rgb()) << clients << " client(s)";
    EXPECT_EQ(remote.samples(), local.samples()) << clients << " client(s)";
  }
  float brightest = 0.0f;
  for (float v : local.rgb()) brightest = std::max(brightest, v);
  EXPECT_GT(brightest, 0.1f);  // the frame is not black
}

using test::RawPeer;

struct BadInput {
  const char* name;
  std::string bytes;
  bool after_handshake;
};

TEST(Farm, BadClientsAreDroppedWhileTheFrameCompletes) {
  const Scene scene = whitted_scene();
  const RenderParams p = small_frame(scene);
  const FrameImage local = render_locally(scene, p);
  const std::vector<BadInput> cases = {
      {"malformed line", "HELLO there\n", false},
      {"http", "GET / HTTP/1.1\r\nHost: x\r\n\r\n", false},
      {"wrong version", "100 HELLO 99\n", false},
      {"block for a frame never asked", "400 BLOCK 77 0 0 12\n123456789012", true},
      {"unknown code", "999 WHAT\n", true},
  };
  for (const BadInput& bad : cases) {
    std::ostringstream log;
    std::optional<ClientThreads> good;
    {
      ServerOptions options;
      options.init = p;
      RenderServer server(scene, options, log);
      RawPeer peer(server.port());
      if (bad.after_handshake) peer.handshake();
      peer.send(bad.bytes);
      const auto reply = peer.read();
      ASSERT_TRUE(reply.has_value()) << bad.name;
      EXPECT_TRUE(protocol::is_error(reply->code)) << bad.name;
      EXPECT_FALSE(peer.read().has_value()) << bad.name << ": connection stays open";
      good.emplace(server.port(), 1);
      ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
      EXPECT_EQ(server.render_frame(p).rgb(), local.rgb()) << bad.name;
    }
    good->join();
    EXPECT_NE(log.str().find("127.0.0.1"), std::string::npos) << "log names the peer";
  }
}

TEST(Farm, ClientLostMidFrameWithATruncatedBlockLosesNothing) {
  const Scene scene = whitted_scene();
  const RenderParams p = small_frame(scene);
  const FrameImage local = render_locally(scene, p);
  std::ostringstream log;
  std::optional<ClientThreads> good;
  {
    ServerOptions options;
    options.init = p;
    RenderServer server(scene, options, log);
    good.emplace(server.port(), 1);
    ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
    // The saboteur joins and gets its blocks, then sends half a block and dies.
    std::thread saboteur([port = server.port(), grid = block_grid(p)] {
      RawPeer peer(port);
      peer.handshake();
      const auto render = peer.read();
      ASSERT_TRUE(render.has_value());
      ASSERT_EQ(render->code, protocol::Code::kRender);
      const protocol::RenderJob job = protocol::parse_render(*render);
      const auto assign = peer.read();
      ASSERT_TRUE(assign.has_value());
      const protocol::BlockList blocks = protocol::parse_assign(*assign, grid);
      peer.send("400 BLOCK " + std::to_string(job.frame) + " " +
                std::to_string(blocks.blocks.front()) + " 0 4096\n" + std::string(100, '\0'));
    });
    ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
    const FrameImage remote = server.render_frame(p);
    saboteur.join();
    EXPECT_EQ(remote.rgb(), local.rgb());
  }
  good->join();
}

}  // namespace
}  // namespace dtracer
