// The client's session without a socket: the blocks its ASSIGNs give it,
// CANCEL, the PILOT / MINIMA step of the adaptive methods, time limits and the
// scene arriving as messages.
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

// A frame's run for `blocks` of frame `frame`.
FrameRun run_for(ClientSession& session, const RenderParams& p, const std::vector<uint32_t>& blocks,
                 FrameSink sink, FrameHooks hooks = {}, uint32_t frame = 5) {
  FrameRun run = session.start({frame, p}, std::move(sink), std::move(hooks));
  run.assign(blocks);
  return run;
}

TEST_F(ClientSessionTest, AFixedFrameSplitOverClientsIsTheOneClientFrameBitForBit) {
  const RenderParams p = tiny_params();
  const FrameImage one = test::render_frame(session, p);
  const BlockGrid grid = block_grid(p);
  for (uint32_t n : {2u, 3u, 4u, 7u}) {
    std::map<uint32_t, int> times;
    FrameImage image(p.width, p.height);
    for (uint32_t i = 0; i < n; ++i) {
      Recorded r;
      uint32_t packets = 0;
      FrameHooks hooks;
      hooks.between_packets = [&] { ++packets; };
      const std::vector<uint32_t> share = grid.interleaved_share(n, i);
      FrameRun run = run_for(session, p, share, r.sink(), hooks);
      run.run_to_end();
      EXPECT_EQ(r.dones, share.empty() ? 0u : 1u);
      EXPECT_EQ(r.block_order, share) << "in the order given";
      EXPECT_EQ(packets > 0, !r.blocks.empty()) << "the heartbeat runs between packets";
      for (auto& [b, result] : r.blocks) {
        EXPECT_EQ(result.frame, 5u);
        ++times[b];
        image.set_block(grid.block(b), BlockRadiance{result.rgb, result.samples, result.variance});
      }
    }
    ASSERT_EQ(times.size(), grid.block_count()) << n << " clients";
    for (const auto& [b, count] : times) EXPECT_EQ(count, 1) << "block " << b;
    EXPECT_EQ(image.rgb(), one.rgb()) << n << " clients";
    EXPECT_EQ(image.samples(), one.samples()) << n << " clients";
  }
  EXPECT_EQ(one.samples(), std::vector<uint32_t>(20 * 12, p.spp));
}

TEST_F(ClientSessionTest, TheMessageSinkSendsWhatTheProtocolReadsBack) {
  const RenderParams p = tiny_params();
  std::vector<Message> sent;
  FrameRun run = session.start({3, p}, message_sink([&](const Message& m) { sent.push_back(m); }));
  run.take(protocol::make_assign({3, {1, 3, 5}}));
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

// Each ASSIGN is answered by one DONE, once its blocks are all sent or
// cancelled; a run with nothing left is idle until the next ASSIGN.
TEST_F(ClientSessionTest, AssignsJoinTheRunAndEachIsAnsweredByADone) {
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kInterval}) {
    RenderParams p = tiny_params(16);
    p.pilot = method;
    Recorded r;
    FrameRun run = session.start({4, p}, r.sink());
    EXPECT_EQ(run.step(), FrameRun::Status::kIdle) << "nothing to do before an ASSIGN";
    EXPECT_FALSE(run.wants(protocol::make_assign({5, {1}}))) << "a newer frame's";
    EXPECT_FALSE(run.wants(protocol::make_render({4, p})));
    const Message first = protocol::make_assign({4, {0, 3}});
    ASSERT_TRUE(run.wants(first));
    run.take(first);
    EXPECT_EQ(run.step(), FrameRun::Status::kWorking) << pilot_method_name(method);
    run.take(protocol::make_assign({4, {1, 4}}));
    run.run_to_end();
    EXPECT_EQ(r.block_order, (std::vector<uint32_t>{0, 3, 1, 4})) << "one after another, as given";
    EXPECT_EQ(r.events.back(), "done");
    EXPECT_EQ(r.dones, 2u);
    EXPECT_EQ(run.held(), 0u);
    EXPECT_EQ(run.status(), FrameRun::Status::kIdle);
    run.take(protocol::make_assign({4, {5}}));
    run.run_to_end();
    EXPECT_EQ(r.dones, 3u);
  }
}

TEST_F(ClientSessionTest, AnAssignOfABlockHeldAlreadyIsRefused) {
  const RenderParams p = tiny_params();
  Recorded r;
  FrameRun run = run_for(session, p, {1, 2}, r.sink());
  try {
    run.take(protocol::make_assign({5, {2, 4}}));
    FAIL() << "a block given twice was taken";
  } catch (const protocol::ProtocolError& e) {
    EXPECT_EQ(e.reply(), Code::kBadSequence);
    EXPECT_NE(std::string(e.what()).find("block 2 of frame 5 is this client's already"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(run.held(), 2u) << "nothing of the refused ASSIGN was taken";
}

// CANCEL drops what is still held; the blocks sent already need nothing.
TEST_F(ClientSessionTest, CancelDropsHeldBlocksUnsent) {
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kInterval, PilotMethod::kSnr}) {
    RenderParams p = tiny_params(16);
    p.pilot = method;
    Recorded r;
    FrameRun run = run_for(session, p, {0, 1, 2}, r.sink());
    run.take(protocol::make_assign({5, {4}}));
    while (r.blocks.empty() && run.status() == FrameRun::Status::kWorking) run.step();
    if (run.status() == FrameRun::Status::kAwaitingMinima) {
      run.set_minima(std::vector<uint32_t>(6, 8));
      while (r.blocks.empty()) run.step();
    }
    ASSERT_EQ(r.block_order, std::vector<uint32_t>{0}) << pilot_method_name(method);
    run.take(protocol::make_cancel({5, {0, 1, 2, 5}}));  // 0 crossed it, 5 was never here
    EXPECT_EQ(r.dones, 1u) << "the first ASSIGN is done: 0 sent, 1 and 2 cancelled";
    EXPECT_EQ(run.held(), 1u);
    run.run_to_end([] { return std::vector<uint32_t>(6, 8); });
    EXPECT_EQ(r.block_order, (std::vector<uint32_t>{0, 4})) << pilot_method_name(method);
    EXPECT_EQ(r.dones, 2u);
  }
}

// Without a time limit a round works on one block: the first is sent before
// the next is begun, so an unbegun block can still go to another client.
TEST_F(ClientSessionTest, WithoutATimeLimitBlocksAreFinishedOneAfterAnother) {
  RenderParams p = tiny_params(32);
  p.pilot = PilotMethod::kInterval;
  Recorded alone;
  FrameRun first = run_for(session, p, {4}, alone.sink());
  first.run_to_end();
  Recorded r;
  FrameRun run = run_for(session, p, {4, 0, 2}, r.sink());
  while (r.blocks.empty()) ASSERT_EQ(run.step(), FrameRun::Status::kWorking);
  EXPECT_EQ(r.block_order, std::vector<uint32_t>{4});
  EXPECT_EQ(run.stats().rays, first.stats().rays) << "nothing of blocks 0 and 2 was traced yet";
  EXPECT_EQ(r.blocks.at(4), alone.blocks.at(4));
}

// Per-block results depend on the block alone: any split of the frame over
// clients, in any order, and blocks handed over after MINIMA (rendered from
// the pilot up with their minimum) give the one-client frame bit for bit.
TEST_F(ClientSessionTest, AnySplitOfTheFrameIsTheOneClientFrameBitForBit) {
  for (PilotMethod method : {PilotMethod::kSnr, PilotMethod::kContrast, PilotMethod::kInterval,
                             PilotMethod::kHalfBuffer, PilotMethod::kOff}) {
    RenderParams p = tiny_params(32);
    p.pilot = method;
    const FrameImage one = test::render_frame(session, p);
    const FrameImage split = test::render_shares(session, p, {{5, 0}, {3}, {1, 4, 2}});
    EXPECT_EQ(split.rgb(), one.rgb()) << pilot_method_name(method);
    EXPECT_EQ(split.samples(), one.samples()) << pilot_method_name(method);
  }
  // snr: client A pilots every block, sends block 0 and is lost; B takes the
  // rest after MINIMA, so it renders their pilots again, then their rounds.
  RenderParams p = tiny_params(32);
  p.pilot = PilotMethod::kSnr;
  const FrameImage one = test::render_frame(session, p);
  const BlockGrid grid = block_grid(p);
  FrameImage image(p.width, p.height);
  std::vector<double> metrics(grid.block_count());
  auto sink = [&image, &grid, &metrics](Recorded& r) {
    FrameSink s = r.sink();
    s.block = [&image, &grid, order = &r.block_order](protocol::BlockResult b) {
      image.set_block(grid.block(b.block), BlockRadiance{b.rgb, b.samples, b.variance});
      order->push_back(b.block);
    };
    s.pilot = [&metrics](const protocol::PilotResult& pilot) {
      metrics[pilot.block] = pilot.metric;
    };
    return s;
  };
  Recorded a, b;
  FrameRun lost = run_for(session, p, {0, 1, 2, 3, 4, 5}, sink(a));
  while (lost.step() == FrameRun::Status::kWorking) {
  }
  const std::vector<uint32_t> minima = block_minima(metrics, p.spp);
  lost.set_minima(minima);
  while (a.block_order.empty()) lost.step();
  ASSERT_EQ(a.block_order, std::vector<uint32_t>{0});
  FrameRun survivor = session.start({5, p}, sink(b));
  survivor.set_minima(minima);
  survivor.assign({1, 2, 3, 4, 5});
  survivor.run_to_end();
  EXPECT_EQ(image.rgb(), one.rgb());
  EXPECT_EQ(image.samples(), one.samples());
}

// snr and contrast send each block's PILOT before any block and then wait
// for the frame's minima; the blocks come only after MINIMA.
TEST_F(ClientSessionTest, SnrAndContrastSendPilotsThenWaitForMinima) {
  for (PilotMethod method : {PilotMethod::kSnr, PilotMethod::kContrast}) {
    RenderParams p = tiny_params(32);
    p.pilot = method;
    const BlockGrid grid = block_grid(p);
    Recorded r;
    FrameRun run = run_for(session, p, {0, 2, 4}, r.sink(), {}, 9);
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
    EXPECT_EQ(run.status(), FrameRun::Status::kWorking);
    run.run_to_end();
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
    FrameRun run = run_for(session, p, {2, 5}, r.sink(), {}, 1);
    FrameRun::Status status;
    while ((status = run.step()) != FrameRun::Status::kIdle) {
      ASSERT_EQ(status, FrameRun::Status::kWorking) << pilot_method_name(method);
    }
    // Blocks go as they converge, one after another; no PILOT.
    EXPECT_EQ(r.events, (std::vector<std::string>{"block 2", "block 5", "done"}))
        << pilot_method_name(method);
    EXPECT_GT(run.rounds(), 1u);
  }
}

// Where the pilot would take every sample (spp <= 4) a frame of any method
// renders as the fixed frame: block after block, in one round, no PILOT.
TEST_F(ClientSessionTest, AMethodWithNothingToAdaptRendersTheFixedFrame) {
  RenderParams fixed = tiny_params(4);
  fixed.pilot = PilotMethod::kOff;
  Recorded expected;
  run_for(session, fixed, {2, 5}, expected.sink(), {}, 1).run_to_end();
  for (PilotMethod method : {PilotMethod::kSnr, PilotMethod::kInterval}) {
    RenderParams p = fixed;
    p.pilot = method;
    Recorded r;
    FrameRun run = run_for(session, p, {2, 5}, r.sink(), {}, 1);
    run.run_to_end();
    EXPECT_EQ(r.events, expected.events) << pilot_method_name(method);
    EXPECT_EQ(run.rounds(), 0u) << pilot_method_name(method);
    for (uint32_t b : {2u, 5u}) {
      EXPECT_EQ(r.blocks[b].rgb, expected.blocks[b].rgb) << pilot_method_name(method);
      EXPECT_EQ(r.blocks[b].samples, expected.blocks[b].samples);
      EXPECT_EQ(r.blocks[b].variance, expected.blocks[b].variance);
    }
  }
  EXPECT_EQ(expected.events, (std::vector<std::string>{"block 2", "block 5", "done"}));
}

// Under a time limit the frame ends when the injected clock says so, and
// still sends every block it holds, with the samples each pixel has.
TEST_F(ClientSessionTest, ATimeLimitStillSendsEveryBlockHeld) {
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kSnr}) {
    RenderParams p = tiny_params(256);
    p.pilot = method;
    p.time_limit = 60.0;  // never reached: the predicate decides
    const BlockGrid grid = block_grid(p);
    Recorded r;
    int asked = 0;
    FrameHooks hooks;
    hooks.seconds_left = [&] { return ++asked > 40 ? 0.0 : 1.0; };
    FrameRun run = run_for(session, p, {1, 3, 5}, r.sink(), hooks, 2);
    FrameRun::Status status;
    while ((status = run.step()) == FrameRun::Status::kWorking) {
    }
    if (status == FrameRun::Status::kAwaitingMinima) status = run.step();  // at the limit: sends
    EXPECT_EQ(status, FrameRun::Status::kIdle);
    // Out of time before the minima came (snr) or before the spp were reached.
    EXPECT_GT(asked, 40) << pilot_method_name(method);
    EXPECT_EQ(r.dones, 1u);
    EXPECT_EQ(r.events.back(), "done");
    ASSERT_EQ(r.blocks.size(), 3u) << pilot_method_name(method);
    uint64_t samples = 0;
    for (uint32_t b : {1u, 3u, 5u}) {
      ASSERT_EQ(r.blocks.count(b), 1u) << "block " << b;
      const protocol::BlockResult& result = r.blocks.at(b);
      EXPECT_EQ(result.samples.size(), grid.block(b).pixel_count());
      for (uint32_t n : result.samples) {
        EXPECT_GE(n, 1u) << "every pixel has its first sample";
        samples += n;
      }
    }
    EXPECT_LT(samples, uint64_t{p.spp} * (8 * 8 + 8 * 4 + 4 * 4)) << "the limit cut it short";
  }
}

// --time-limit and --target-error together: the frame stops at whichever
// comes first. A loose target ends it while the clock has time left (the
// rounds are allocated: the clock is asked); a target out of reach ends it
// when the clock runs out, every block sent, short of the maximum.
TEST_F(ClientSessionTest, ATimeLimitAndATargetErrorStopAtWhicheverComesFirst) {
  const BlockGrid grid = block_grid(tiny_params());
  const std::vector<uint32_t> all = grid.interleaved_share(1, 0);
  for (const double target : {0.05, 1e-9}) {
    RenderParams p = tiny_params(4096);
    p.pilot = PilotMethod::kInterval;
    p.time_limit = 60.0;
    p.target_error = target;
    Recorded r;
    int asked = 0;
    FrameHooks hooks;
    const bool reachable = target > 1e-3;
    // Reachable: the clock says 30 s are left, forever. Out of reach: it
    // runs out after 300 questions.
    hooks.seconds_left = [&] { return ++asked <= 300 || reachable ? 30.0 : 0.0; };
    FrameRun run = run_for(session, p, all, r.sink(), hooks);
    run.run_to_end();
    ASSERT_EQ(r.blocks.size(), all.size()) << "target " << target;
    EXPECT_GT(asked, 0) << "the clock was asked";
    uint64_t samples = 0, pixels = 0;
    for (const auto& [b, result] : r.blocks) {
      for (uint32_t n : result.samples) samples += n, ++pixels;
    }
    EXPECT_LT(samples, pixels * p.spp / 8) << "target " << target;
    std::vector<float> variance;
    std::vector<uint32_t> counts;
    for (uint32_t b : all) {
      const protocol::BlockResult& result = r.blocks.at(b);
      variance.insert(variance.end(), result.variance.begin(), result.variance.end());
      counts.insert(counts.end(), result.samples.begin(), result.samples.end());
    }
    const double estimate = estimated_rmse(variance, counts);
    if (reachable) {
      EXPECT_LE(estimate, target) << "the target ended it";
    } else {
      EXPECT_GT(asked, 300) << "the clock ended it";
      EXPECT_GT(estimate, 1e3 * target);
    }
  }
}

// Blocks handed over after the limit (a lost client's) still get their
// first round: one sample per pixel, honestly counted, and no more.
TEST_F(ClientSessionTest, BlocksTakenAfterTheLimitGetOneSamplePerPixel) {
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kInterval, PilotMethod::kSnr}) {
    RenderParams p = tiny_params(256);
    p.pilot = method;
    p.time_limit = 1.0;
    Recorded r;
    uint32_t packets = 0;
    FrameHooks hooks;
    hooks.between_packets = [&] { ++packets; };
    hooks.seconds_left = [] { return 0.0; };
    FrameRun run = run_for(session, p, {0, 4}, r.sink(), hooks);
    EXPECT_EQ(run.step(), FrameRun::Status::kWorking) << "the first round";
    EXPECT_EQ(run.step(), FrameRun::Status::kIdle) << "then everything goes";
    ASSERT_EQ(r.blocks.size(), 2u);
    for (const auto& [b, result] : r.blocks) {
      EXPECT_EQ(result.samples, std::vector<uint32_t>(result.samples.size(), 1u))
          << pilot_method_name(method) << " block " << b;
    }
    EXPECT_GT(packets, 0u) << "the heartbeat still runs";
    EXPECT_EQ(r.dones, 1u);
  }
}

// Without a time limit the predicate is not asked: a frame runs to its end.
TEST_F(ClientSessionTest, WithoutATimeLimitTheClockIsNotAsked) {
  RenderParams p = tiny_params(16);
  p.pilot = PilotMethod::kInterval;
  Recorded r;
  FrameHooks hooks;
  hooks.seconds_left = [] { return 0.0; };
  FrameRun run = run_for(session, p, {0, 1, 2, 3, 4, 5}, r.sink(), hooks, 0);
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
    session.start({0, p}, {});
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
  ASSERT_TRUE(session.handle(protocol::make_init(p)));
  ASSERT_TRUE(session.has_scene());
  EXPECT_EQ(session.init(), test::init_info(p));
  EXPECT_THROW(session.handle(protocol::make_error(Code::kError, "boom")), std::runtime_error);
  // What was received renders as the scene itself does in this process.
  EXPECT_EQ(test::render_frame(session, p).rgb(), test::render_locally(tiny_scene(), p).rgb());
}

// What no run took: of a frame the camera has left, moot; of any other, 503.
TEST(ClientSession, FrameMessagesNoRunTookAreIgnoredWhenStaleAndRefusedOtherwise) {
  EmbreeDevice device;
  const RenderParams p = tiny_params();
  ClientSession session(device, tiny_scene(), test::init_info(p));
  EXPECT_THROW(session.handle(protocol::make_assign({0, {1}})), protocol::ProtocolError)
      << "before any RENDER";
  session.start({3, p}, {});
  session.start({4, p}, {});  // the camera moved on
  EXPECT_FALSE(session.handle(protocol::make_minima({3, std::vector<uint32_t>(6, 1)})));
  EXPECT_FALSE(session.handle(protocol::make_assign({3, {1}})));
  EXPECT_FALSE(session.handle(protocol::make_cancel({3, {1}})));
  for (const Message& m : {protocol::make_assign({4, {1}}), protocol::make_assign({5, {1}})}) {
    try {
      session.handle(m);
      FAIL() << "taken: " << protocol::format(m);
    } catch (const protocol::ProtocolError& e) {
      EXPECT_EQ(e.reply(), Code::kBadSequence);
      EXPECT_NE(std::string(e.what()).find("which has no RENDER here"), std::string::npos);
    }
  }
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
  FrameRun run = run_for(session, p, {0, 1, 2, 3, 4, 5}, r.sink());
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
