// Clients come and go on loopback: killed mid-frame, silent, or joining late,
// and no frame data is lost (rendering is deterministic per block, so the
// frame equals a clean render bit for bit).
#include <gtest/gtest.h>
#include <signal.h>

#include <atomic>
#include <regex>
#include <sstream>
#include <thread>

#include "client/net/render_client.h"
#include "core/loader/scene_loader.h"
#include "core/protocol/protocol.h"
#include "core/render/render.h"
#include "core/util/asio.h"
#include "server/farm/local_clients.h"
#include "server/farm/render_server.h"
#include "tests/support/raw_peer.h"
#include "tests/support/test_render.h"

namespace dtracer {
namespace {

using namespace std::chrono_literals;
namespace asio = boost::asio;
using asio::ip::tcp;

Scene whitted() {
  return test::load_repo_scene("whitted");
}

// A real client on a thread, until the server says QUIT or drops it.
std::thread client_thread(uint16_t port) {
  return std::thread([port] {
    std::ostringstream client_log;
    ClientOptions options;
    options.port = port;
    run_client(options, client_log);
  });
}

FrameImage clean_render(const Scene& scene, const RenderParams& p) {
  return test::render_locally(scene, p);
}

// A client on a thread that answers the scene like a real one, takes its
// blocks and then says nothing at all (no BLOCK, no DONE, no ALIVE), until
// the server drops it.
std::thread mute_client(uint16_t port) {
  return std::thread([port] {
    asio::io_context io;
    tcp::socket socket(io);
    socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    protocol::MessageParser parser;
    asio::write(socket, asio::buffer(protocol::format(protocol::make_hello())));
    std::array<char, 65536> buffer;
    while (true) {
      boost::system::error_code error;
      const size_t n = socket.read_some(asio::buffer(buffer), error);
      if (error) return;  // the server dropped us
      parser.feed(std::string_view(buffer.data(), n));
      while (auto m = parser.next()) {
        const auto code = static_cast<unsigned>(m->code);
        if (code >= 200 && code <= 212) {  // SCENE, the scene and INIT
          asio::write(socket, asio::buffer(protocol::format(protocol::make_ok())));
        }
      }
    }
  });
}

// A client that takes its blocks and says it is still at work on them (ALIVE
// every 50 ms), but never delivers: a straggler behind a link that carries
// nothing. It ends when the server drops it or `done` is set.
std::thread alive_mute_client(uint16_t port, const std::atomic<bool>& done) {
  return std::thread([port, &done] {
    asio::io_context io;
    tcp::socket socket(io);
    socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    socket.non_blocking(true);
    protocol::MessageParser parser;
    asio::write(socket, asio::buffer(protocol::format(protocol::make_hello())));
    std::array<char, 65536> buffer;
    std::optional<uint32_t> frame;
    while (!done) {
      boost::system::error_code error;
      const size_t n = socket.read_some(asio::buffer(buffer), error);
      if (error && error != asio::error::would_block) return;  // the server dropped us
      parser.feed(std::string_view(buffer.data(), n));
      while (auto m = parser.next()) {
        const auto code = static_cast<unsigned>(m->code);
        if (code >= 200 && code <= 212) {  // SCENE, the scene and INIT
          asio::write(socket, asio::buffer(protocol::format(protocol::make_ok())));
        }
        if (m->code == protocol::Code::kAssign) frame = protocol::frame_number(*m);
      }
      if (frame) asio::write(socket, asio::buffer(protocol::format(protocol::make_alive(*frame))));
      std::this_thread::sleep_for(50ms);
    }
  });
}

// A frame whose spp the limit cannot reach.
RenderParams time_limited_frame(const Scene& scene, double seconds) {
  RenderParams p = test::small_frame(scene, 1u << 20);
  p.time_limit = seconds;
  return p;
}

// Every pixel has its first sample and, cut by the limit, fewer than its spp.
void expect_honest_counts(const FrameImage& image, const RenderParams& p) {
  for (uint32_t n : image.samples()) {
    ASSERT_GE(n, 1u);
    ASSERT_LT(n, p.spp);
  }
}

TEST(FarmResilience, KillNineMidFrameLosesNothing) {
  const Scene scene = whitted();
  const RenderParams p = test::small_frame(scene, 64);
  const FrameImage clean = clean_render(scene, p);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  std::optional<LocalClients> clients;
  RenderServer server(scene, options, log);
  clients.emplace(DTRACER_CLIENT_EXE, server.port(), 2, "");
  ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
  std::atomic<int> blocks{0};
  const pid_t victim = clients->pid(1);
  const FrameImage image = server.render_frame(p, [&](const Block&, const FrameImage&) {
    if (++blocks == 3) kill(victim, SIGKILL);  // mid-frame: 3 of 24 blocks in
  });
  EXPECT_EQ(image.rgb(), clean.rgb());
  EXPECT_EQ(image.samples(), clean.samples());
  EXPECT_EQ(server.clients().size(), 1u);
  // The log says what the lost client left unfinished, each line stamped in UTC.
  const std::string text = log.str();
  EXPECT_TRUE(std::regex_search(
      text, std::regex("127\\.0\\.0\\.1:[0-9]+ was lost with block\\(s\\) [0-9 ]+ of frame 1 "
                       "unfinished; they go to (the queue|[0-9 ]+ to 127\\.0\\.0\\.1:[0-9]+)")))
      << text;
  EXPECT_TRUE(std::regex_search(
      text, std::regex("^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\\.[0-9]{3}Z "
                       "dtracer_server: ")))
      << text;
}

// A client that takes its blocks and then says nothing at all.
TEST(FarmResilience, SilentClientIsDroppedAndTheFrameDoesNotWaitForIt) {
  const Scene scene = whitted();
  const RenderParams p = test::small_frame(scene, 4);
  const FrameImage clean = clean_render(scene, p);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  options.client_timeout = 0.5;
  std::optional<std::thread> good;
  {
    RenderServer server(scene, options, log);
    std::thread mute = mute_client(server.port());
    ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
    good.emplace(client_thread(server.port()));
    ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
    // The good client backs up the mute one's blocks: the frame does not wait for the drop.
    const FrameImage image = server.render_frame(p);
    EXPECT_EQ(image.rgb(), clean.rgb());
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    while (server.clients().size() > 1 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(10ms);
    }
    EXPECT_NE(log.str().find("silent for"), std::string::npos) << log.str();
    mute.join();
  }
  good->join();
}

// Backups finish every frame without a silent client, and each new frame
// gives it blocks again: frames that each end well within --client-timeout
// must not restart its silence, or it is never dropped and costs every
// frame its blocks' backups.
TEST(FarmResilience, SilentClientIsDroppedThoughEveryFrameEndsBeforeTheTimeout) {
  const Scene scene = whitted();
  const RenderParams p = test::small_frame(scene, 1);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  options.client_timeout = 0.5;
  std::optional<std::thread> good;
  {
    RenderServer server(scene, options, log);
    std::thread mute = mute_client(server.port());
    ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
    good.emplace(client_thread(server.port()));
    ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
    // Frame after frame, each far shorter than the timeout; 40 timeouts as a hang guard.
    const auto give_up = std::chrono::steady_clock::now() + 20s;
    while (server.clients().size() > 1 && std::chrono::steady_clock::now() < give_up) {
      server.render_frame(p);
    }
    EXPECT_EQ(server.clients().size(), 1u) << "the silent client was never dropped";
    EXPECT_NE(log.str().find("silent for"), std::string::npos) << log.str();
    mute.join();
  }
  good->join();
}

// Clients that are lost mid-frame in adaptive frames: their unfinished
// blocks (pilots included) go to the others, and the frame is still the
// one-client frame bit for bit.
TEST(FarmResilience, ClientLostMidAdaptiveFrameLosesNothing) {
  const Scene scene = whitted();
  for (const PilotMethod method : {PilotMethod::kSnr, PilotMethod::kInterval}) {
    RenderParams p = test::small_frame(scene, 64);
    p.pilot = method;
    const FrameImage clean = clean_render(scene, p);
    std::ostringstream log;
    ServerOptions options;
    options.init = p;
    std::optional<LocalClients> clients;
    RenderServer server(scene, options, log);
    clients.emplace(DTRACER_CLIENT_EXE, server.port(), 3, "");
    ASSERT_TRUE(server.wait_for_ready_clients(3, 60s));
    std::atomic<int> blocks{0};
    const pid_t victim = clients->pid(2);
    const FrameImage image = server.render_frame(p, [&](const Block&, const FrameImage&) {
      if (++blocks == 3) kill(victim, SIGKILL);
    });
    EXPECT_EQ(image.rgb(), clean.rgb()) << pilot_method_name(method);
    EXPECT_EQ(image.samples(), clean.samples()) << pilot_method_name(method);
    EXPECT_EQ(server.clients().size(), 2u);
  }
}

// Under a time limit a lost client's blocks are dealt out over the others,
// which render them until the limit (or give them their first sample, past
// it): the frame completes, every count honest.
TEST(FarmResilience, TimeLimitedFrameWithALostClientCompletesWithHonestCounts) {
  const Scene scene = whitted();
  const RenderParams p = time_limited_frame(scene, 1.0);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  std::optional<LocalClients> clients;
  RenderServer server(scene, options, log);
  clients.emplace(DTRACER_CLIENT_EXE, server.port(), 2, "");
  ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
  const uint32_t id = server.begin_frame(p);
  std::this_thread::sleep_for(300ms);  // mid-frame: nothing is sent before the limit
  kill(clients->pid(1), SIGKILL);
  const std::optional<FrameImage> image = server.wait_frame(id, 60s);
  ASSERT_TRUE(image.has_value()) << log.str();
  expect_honest_counts(*image, p);
  EXPECT_NE(log.str().find("was lost with block(s)"), std::string::npos) << log.str();
}

// A time-limited frame does not wait for a client that never delivers (but
// keeps saying it is at work): at 1.2x the limit its blocks are backed up
// at the client that has delivered its own, which gives each its first
// round, and the frame completes with honest counts.
TEST(FarmResilience, AnOverdueTimeLimitedFrameBacksUpAClientThatNeverDelivers) {
  const Scene scene = whitted();
  const RenderParams p = time_limited_frame(scene, 0.5);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  std::atomic<bool> done{false};
  std::optional<std::thread> good, straggler;
  {
    RenderServer server(scene, options, log);
    straggler.emplace(alive_mute_client(server.port(), done));
    ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
    good.emplace(client_thread(server.port()));
    ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
    const uint32_t id = server.begin_frame(p);
    const std::optional<FrameImage> image = server.wait_frame(id, 30s);
    done = true;
    ASSERT_TRUE(image.has_value()) << log.str();
    expect_honest_counts(*image, p);
    EXPECT_NE(log.str().find("still owed"), std::string::npos) << log.str();
  }
  straggler->join();
  good->join();
}

// A peer that takes its blocks and never delivers them (a straggler at its
// worst): a client that joins mid-frame takes the rest of the frame, then
// backup copies of the straggler's blocks, and the frame completes, the
// same bit for bit.
TEST(FarmResilience, AClientThatJoinsMidFrameTakesPartAndBacksUpAStraggler) {
  const Scene scene = whitted();
  const RenderParams p = test::small_frame(scene, 8);
  const FrameImage clean = clean_render(scene, p);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  std::optional<std::thread> joiner;
  {
    RenderServer server(scene, options, log);
    test::RawPeer straggler(server.port());
    straggler.handshake();
    ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
    const uint32_t id = server.begin_frame(p);
    const std::optional<protocol::Message> render = straggler.read();
    ASSERT_TRUE(render && render->code == protocol::Code::kRender);
    const std::optional<protocol::Message> assign = straggler.read();
    ASSERT_TRUE(assign && assign->code == protocol::Code::kAssign);
    EXPECT_FALSE(server.wait_frame(id, 100ms)) << "the frame waits for the straggler's blocks";
    joiner.emplace(client_thread(server.port()));
    const std::optional<FrameImage> image = server.wait_frame(id, 60s);
    ASSERT_TRUE(image.has_value());
    EXPECT_EQ(image->rgb(), clean.rgb());
    EXPECT_EQ(image->samples(), clean.samples());
    // The straggler is told to drop what the joiner delivered for it.
    const std::optional<protocol::Message> cancel = straggler.read();
    ASSERT_TRUE(cancel.has_value());
    EXPECT_EQ(cancel->code, protocol::Code::kCancel);
    const std::vector<ClientStatus> status = server.clients();
    ASSERT_EQ(status.size(), 2u);
    EXPECT_EQ(status[0].blocks, 0u);
    EXPECT_EQ(status[1].blocks, block_grid(p).block_count());
  }
  joiner->join();
}

// A client that joins a time-limited frame early takes its share of the
// blocks (the holder is told to CANCEL them) and renders them in what is
// left of the limit; when the holder is lost, it takes the rest.
TEST(FarmResilience, AClientThatJoinsATimeLimitedFrameEarlyTakesItsShare) {
  const Scene scene = whitted();
  RenderParams p = test::small_frame(scene, 1u << 20);
  p.time_limit = 2.0;
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  std::optional<std::thread> joiner;
  {
    RenderServer server(scene, options, log);
    std::optional<test::RawPeer> holder(std::in_place, server.port());
    holder->handshake();
    ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
    const auto start = std::chrono::steady_clock::now();
    const uint32_t id = server.begin_frame(p);
    const std::optional<protocol::Message> render = holder->read();
    ASSERT_TRUE(render && render->code == protocol::Code::kRender);
    const std::optional<protocol::Message> assign = holder->read();
    ASSERT_TRUE(assign && assign->code == protocol::Code::kAssign);
    const protocol::BlockList all = protocol::parse_assign(*assign, block_grid(p));
    EXPECT_EQ(all.blocks.size(), block_grid(p).block_count()) << "dealt out whole";
    joiner.emplace(client_thread(server.port()));
    ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
    if (std::chrono::steady_clock::now() - start > 900ms) {
      GTEST_SKIP() << "the joiner took more than half the limit to get ready";
    }
    const std::optional<protocol::Message> cancel = holder->read();
    ASSERT_TRUE(cancel.has_value());
    ASSERT_EQ(cancel->code, protocol::Code::kCancel);
    const size_t moved = protocol::parse_cancel(*cancel, block_grid(p)).blocks.size();
    EXPECT_EQ(moved, all.blocks.size() / 2);
    holder.reset();  // lost: the joiner takes the rest
    const std::optional<FrameImage> image = server.wait_frame(id, 60s);
    ASSERT_TRUE(image.has_value());
    for (uint32_t n : image->samples()) {
      ASSERT_GE(n, 1u);
      ASSERT_LT(n, p.spp);
    }
  }
  joiner->join();
}

TEST(FarmResilience, AClientThatJoinsBetweenFramesTakesPartInTheNext) {
  const Scene scene = whitted();
  const RenderParams p = test::small_frame(scene, 2);
  const FrameImage clean = clean_render(scene, p);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  std::vector<std::thread> clients;
  auto start_client = [&](uint16_t port) { clients.push_back(client_thread(port)); };
  {
    RenderServer server(scene, options, log);
    start_client(server.port());
    ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
    EXPECT_EQ(server.render_frame(p).rgb(), clean.rgb());
    start_client(server.port());
    ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
    EXPECT_EQ(server.render_frame(p).rgb(), clean.rgb());
    const std::vector<ClientStatus> status = server.clients();
    ASSERT_EQ(status.size(), 2u);
    const BlockGrid grid = block_grid(p);
    EXPECT_EQ(status[0].blocks + status[1].blocks, 2ull * grid.block_count());
    EXPECT_GT(status[1].blocks, 0u) << "the joiner took blocks of frame 2";
  }
  for (auto& t : clients) t.join();
}

// The work queue: blocks go to whoever is free; the same pixels. Idle after
// their last DONE, nobody is taken for silent.
TEST(FarmResilience, TheWorkQueueGivesTheSameFrameAndFeedsEveryClient) {
  const Scene scene = whitted();
  const RenderParams p = test::small_frame(scene, 8);
  const FrameImage clean = clean_render(scene, p);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  options.client_timeout = 5.0;
  std::vector<std::thread> clients;
  {
    RenderServer server(scene, options, log);
    for (int i = 0; i < 2; ++i) clients.push_back(client_thread(server.port()));
    ASSERT_TRUE(server.wait_for_ready_clients(2, 60s));
    for (int frame = 0; frame < 2; ++frame) {
      const FrameImage image = server.render_frame(p);
      EXPECT_EQ(image.rgb(), clean.rgb());
      EXPECT_EQ(image.samples(), clean.samples());
    }
    const std::vector<ClientStatus> status = server.clients();
    ASSERT_EQ(status.size(), 2u);
    EXPECT_EQ(status[0].blocks + status[1].blocks, 2ull * block_grid(p).block_count());
    EXPECT_GT(status[0].blocks, 0u);
    EXPECT_GT(status[1].blocks, 0u);
    std::this_thread::sleep_for(200ms);
    EXPECT_EQ(server.clients().size(), 2u);
  }
  for (auto& t : clients) t.join();
}

// --max-failures: an address that keeps breaking the protocol is turned away.
TEST(FarmResilience, AddressThatKeepsFailingIsBlocklisted) {
  const Scene scene = whitted();
  std::ostringstream log;
  ServerOptions options;
  options.init = test::small_frame(scene, 1);
  options.max_failures = 2;
  RenderServer server(scene, options, log);
  auto exchange = [&](const std::string& bytes) {
    asio::io_context io;
    tcp::socket socket(io);
    socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), server.port()));
    asio::write(socket, asio::buffer(bytes));
    protocol::MessageParser parser;
    std::array<char, 4096> buffer;
    boost::system::error_code error;
    while (!error) {
      const size_t n = socket.read_some(asio::buffer(buffer), error);
      parser.feed(std::string_view(buffer.data(), n));
    }
    std::optional<protocol::Message> reply = parser.next();
    return reply ? std::string(protocol::free_text(*reply)) : std::string();
  };
  EXPECT_FALSE(exchange("garbage\n").empty());  // a 5xx each time
  EXPECT_FALSE(exchange("OK\n").empty());
  EXPECT_NE(exchange("100 HELLO 3\n").find("blocklisted after 2 failures"), std::string::npos);
}

TEST(FarmResilience, WithNoClientTheFrameWaitsAndSaysSo) {
  const Scene scene = whitted();
  const RenderParams p = test::small_frame(scene, 1);
  std::ostringstream log;
  ServerOptions options;
  options.init = p;
  std::optional<std::thread> late;
  {
    RenderServer server(scene, options, log);
    const uint32_t id = server.begin_frame(p);
    EXPECT_FALSE(server.wait_frame(id, 200ms).has_value());
    EXPECT_NE(log.str().find("no client is ready"), std::string::npos);
    late.emplace(client_thread(server.port()));
    EXPECT_TRUE(server.wait_frame(id, 60s).has_value());
  }
  late->join();
}

}  // namespace
}  // namespace dtracer
