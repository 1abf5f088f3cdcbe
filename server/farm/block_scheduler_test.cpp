// The farm's scheduling decisions, as events in and sends out: no socket, no
// thread, no clock. The farm tests (tests/farm/) run the same decisions over TCP.
#include "server/farm/block_scheduler.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <map>
#include <set>
#include <vector>

#include "core/adaptive/adaptive.h"

namespace dtracer {
namespace {

using Send = BlockScheduler::Send;
using Sends = BlockScheduler::Sends;
using Receipt = BlockScheduler::Receipt;
using Blocks = std::vector<uint32_t>;

Send render(uint64_t client) {
  return {Send::What::kRender, client, {}};
}
Send minima(uint64_t client) {
  return {Send::What::kMinima, client, {}};
}
Send assign(uint64_t client, Blocks blocks) {
  return {Send::What::kAssign, client, blocks};
}
Send cancel(uint64_t client, Blocks blocks) {
  return {Send::What::kCancel, client, blocks};
}

RenderParams frame_of(uint32_t width, uint32_t height, uint32_t block, uint32_t spp) {
  RenderParams params;
  params.width = width;
  params.height = height;
  params.block_width = params.block_height = block;
  params.spp = spp;
  return params;
}

// 8 x 6 pixels in 2 x 2 blocks: 4 columns, 3 rows, 12 blocks.
RenderParams twelve_blocks() {
  return frame_of(8, 6, 2, 16);
}

RenderParams twelve_adaptive_blocks(PilotMethod method) {
  RenderParams params = twelve_blocks();
  params.spp = 64;  // above 4, so the method is not turned off
  params.pilot = method;
  return params;
}

RenderParams twelve_timed_blocks(double seconds = 10.0) {
  RenderParams params = twelve_blocks();
  params.time_limit = seconds;
  return params;
}

// The clients' side: each holds what it was assigned, in order, and
// delivers (or pilots) the first block it holds when the test says so.
class Clients {
 public:
  explicit Clients(BlockScheduler& schedule) : schedule_(schedule) {}

  Sends apply(Sends sends) {
    for (const Send& send : sends) {
      std::deque<uint32_t>& held = held_[send.client];
      if (send.what == Send::What::kAssign) {
        held.insert(held.end(), send.blocks.begin(), send.blocks.end());
        for (uint32_t b : send.blocks) ++assigned_[b];
        EXPECT_EQ(rendered_.count(send.client), 1u) << "ASSIGN before RENDER to " << send.client;
      } else if (send.what == Send::What::kCancel) {
        for (uint32_t b : send.blocks) std::erase(held, b);
      } else if (send.what == Send::What::kRender) {
        EXPECT_TRUE(rendered_.insert(send.client).second) << "a second RENDER to " << send.client;
      }
    }
    return sends;
  }

  // The client delivers the first block it holds; what the scheduler sends.
  Sends deliver(uint64_t client) {
    std::deque<uint32_t>& held = held_[client];
    EXPECT_FALSE(held.empty()) << client << " holds nothing";
    if (held.empty()) return {};
    const uint32_t block = held.front();
    held.pop_front();
    delivered_.push_back(block);
    const BlockScheduler::Outcome outcome = schedule_.block_received(client, block);
    EXPECT_EQ(outcome.receipt, Receipt::kAccepted) << "block " << block << " from " << client;
    return apply(outcome.sends);
  }

  // The client sends the PILOT of the first block it holds without one.
  Sends pilot(uint64_t client, double metric) {
    for (uint32_t b : held_[client]) {
      if (piloted_.insert(b).second) {
        const BlockScheduler::Outcome outcome = schedule_.pilot_received(client, b, metric);
        EXPECT_EQ(outcome.receipt, Receipt::kAccepted) << "pilot " << b << " from " << client;
        return apply(outcome.sends);
      }
    }
    ADD_FAILURE() << client << " has no block left to pilot";
    return {};
  }

  const std::deque<uint32_t>& held(uint64_t client) { return held_[client]; }
  int times_assigned(uint32_t block) const {
    const auto found = assigned_.find(block);
    return found == assigned_.end() ? 0 : found->second;
  }
  const std::vector<uint32_t>& delivered() const { return delivered_; }

 private:
  BlockScheduler& schedule_;
  std::map<uint64_t, std::deque<uint32_t>> held_;
  std::map<uint32_t, int> assigned_;
  std::set<uint64_t> rendered_;
  std::set<uint32_t> piloted_;
  std::vector<uint32_t> delivered_;
};

// ---- the work queue (no time limit) ----

TEST(BlockScheduler, EveryReadyClientGetsTheRenderAndTwoBlocksInIdOrder) {
  BlockScheduler schedule(5, twelve_blocks());
  EXPECT_FALSE(schedule.timed());
  const std::vector<uint64_t> ready = {3, 7, 9};
  EXPECT_EQ(schedule.start(ready), (Sends{render(3), assign(3, {0, 1}), render(7),
                                          assign(7, {2, 3}), render(9), assign(9, {4, 5})}));
  const protocol::RenderJob job = schedule.job();
  EXPECT_EQ(job.frame, 5u);
  EXPECT_EQ(job.params.width, 8u);
  EXPECT_EQ(job.params.spp, 16u);
  EXPECT_EQ(schedule.held_by(7), (Blocks{2, 3}));
}

TEST(BlockScheduler, EachResultBringsTheNextBlockOfTheQueue) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));  // 1: 0 1, 2: 2 3
  EXPECT_EQ(clients.deliver(2), Sends{assign(2, {4})});
  EXPECT_EQ(clients.deliver(2), Sends{assign(2, {5})});
  EXPECT_EQ(clients.deliver(1), Sends{assign(1, {6})});
  EXPECT_EQ(clients.held(2), (std::deque<uint32_t>{4, 5}));
}

// 640x480 in 32x32 blocks: 300 of them, each a fraction of a millisecond at 1 spp.
RenderParams three_hundred_blocks() {
  return frame_of(640, 480, 32, 1);
}

// A client runs low (below half of a refill, at least kAhead) before it is
// given more, and then is topped up to a quarter of an even share of the
// blocks left, at most kMostAhead: 300 blocks over 2 clients go out 16 at
// first and in 8s or more while 128 or more are left, then in ever fewer,
// the last two at a time.
TEST(BlockScheduler, ManyBlocksGoOutInSharesOfWhatIsLeft) {
  BlockScheduler schedule(1, three_hundred_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  const Sends start = clients.apply(schedule.start(ready));
  ASSERT_EQ(start.size(), 4u);
  EXPECT_EQ(start[1].blocks.size(), 16u);  // 300 / (4 x 2) = 37, at most 16
  EXPECT_EQ(start[3].blocks.size(), 16u);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(clients.deliver(1), Sends{}) << i;  // 8 left: enough
  const Sends more = clients.deliver(1);  // 7 left: topped up to 16
  ASSERT_EQ(more.size(), 1u);
  EXPECT_EQ(more[0].blocks, (Blocks{32, 33, 34, 35, 36, 37, 38, 39, 40}));
  // Client 1 delivers two blocks to each one of client 2's (twice as fast).
  std::vector<size_t> sizes;
  for (int turn = 0; !schedule.complete(); ++turn) {
    const uint64_t client = turn % 3 == 2 ? 2 : 1;
    if (clients.held(client).empty()) continue;
    for (const Send& send : clients.deliver(client)) {
      if (send.what == Send::What::kAssign) sizes.push_back(send.blocks.size());
    }
  }
  EXPECT_LT(sizes.size(), 60u) << "300 blocks, one ASSIGN each before";
  ASSERT_GE(sizes.size(), 2u);
  EXPECT_LE(sizes.back(), BlockScheduler::kAhead);
  for (uint32_t b = 0; b < 300; ++b) EXPECT_GE(clients.times_assigned(b), 1) << b;
}

// Once the queue is empty, backups still go one at a time, whatever the share.
TEST(BlockScheduler, BackupsOfAManyBlockFrameGoTwoAtMost) {
  BlockScheduler schedule(1, three_hundred_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));
  // Client 2 never delivers: client 1 takes the queue, then backs up client 2.
  size_t most = 0;
  while (!schedule.complete()) {
    for (const Send& send : clients.deliver(1)) {
      if (send.what == Send::What::kAssign && clients.times_assigned(send.blocks.front()) > 1)
        most = std::max(most, send.blocks.size());
    }
  }
  EXPECT_GT(most, 0u) << "no backups";
  EXPECT_LE(most, size_t{BlockScheduler::kAhead});
}

TEST(BlockScheduler, ABlockIsAcceptedOnlyFromAClientThatWasGivenIt) {
  BlockScheduler schedule(1, twelve_blocks());
  const std::vector<uint64_t> ready = {3, 7};
  schedule.start(ready);
  EXPECT_EQ(schedule.block_received(7, 3).receipt, Receipt::kAccepted);
  EXPECT_EQ(schedule.block_received(7, 0).receipt, Receipt::kNotOwned);   // client 3's
  EXPECT_EQ(schedule.block_received(3, 9).receipt, Receipt::kNotOwned);   // nobody's yet
  EXPECT_EQ(schedule.block_received(42, 1).receipt, Receipt::kNotOwned);  // no client of the frame
  EXPECT_EQ(schedule.block_received(3, 12).receipt, Receipt::kNotOwned);  // beyond the grid
}

TEST(BlockScheduler, RepeatedBlockIsDroppedAndCountsOnce) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1};
  clients.apply(schedule.start(ready));
  for (int i = 0; i < 11; ++i) clients.deliver(1);
  EXPECT_EQ(schedule.block_received(1, 10).receipt, Receipt::kRepeat);
  EXPECT_FALSE(schedule.complete());  // the repeat did not stand in for block 11
  clients.deliver(1);
  EXPECT_TRUE(schedule.complete());
  EXPECT_EQ(schedule.block_received(1, 11).receipt, Receipt::kRepeat);
}

TEST(BlockScheduler, WithNoClientReadyTheFirstReadyOneStartsTheFrame) {
  BlockScheduler schedule(1, twelve_blocks());
  EXPECT_EQ(schedule.start({}), Sends{});
  EXPECT_TRUE(schedule.stranded());
  // Alone, it tops up to a quarter of the 12 blocks left.
  EXPECT_EQ(schedule.client_ready(4), (Sends{render(4), assign(4, {0, 1, 2})}));
  EXPECT_FALSE(schedule.stranded());
}

// Before: a client that got ready mid-frame waited for the next frame.
TEST(BlockScheduler, ALateJoinerTakesBlocksOfTheCurrentFrameAtOnce) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));
  clients.deliver(1);  // 1 takes block 4
  EXPECT_EQ(clients.apply(schedule.client_ready(3)), (Sends{render(3), assign(3, {5, 6})}));
  EXPECT_EQ(clients.deliver(3), Sends{assign(3, {7})});
}

// Before: all of a lost client's blocks went to one survivor, received ones
// included, while the others sat idle.
TEST(BlockScheduler, ALostClientsUnreceivedBlocksGoToEverySurvivorAndItsReceivedOnesStay) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2, 3};
  clients.apply(schedule.start(ready));                  // 1: 0 1, 2: 2 3, 3: 4 5
  EXPECT_EQ(clients.deliver(2), Sends{assign(2, {6})});  // block 2 is in
  ASSERT_EQ(schedule.held_by(2), (Blocks{3, 6}));
  // Both survivors are busy: the lost blocks wait at the front of the queue...
  EXPECT_EQ(clients.apply(schedule.client_lost(2)), Sends{});
  EXPECT_EQ(schedule.block_received(2, 2).receipt, Receipt::kNotOwned)
      << "gone with its connection";
  // ...and go to whichever survivor asks next, one each.
  EXPECT_EQ(clients.deliver(1), Sends{assign(1, {3})});
  EXPECT_EQ(clients.deliver(3), Sends{assign(3, {6})});
  EXPECT_EQ(clients.deliver(3), Sends{assign(3, {7})});
  while (!schedule.complete()) {
    clients.deliver(clients.held(1).empty() ? 3 : 1);
  }
  EXPECT_EQ(clients.times_assigned(2), 1) << "a received block is never rendered again";
  std::vector<uint32_t> delivered = clients.delivered();
  std::sort(delivered.begin(), delivered.end());
  EXPECT_EQ(delivered, (Blocks{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}));
}

TEST(BlockScheduler, SurvivorsWithRoomTakeALostClientsBlocksAtOnce) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));            // 1: 0 1, 2: 2 3
  for (int i = 0; i < 5; ++i) clients.deliver(1);  // 1 holds 7 8; the queue has 9 10 11
  ASSERT_EQ(schedule.held_by(1), (Blocks{7, 8}));
  clients.apply(schedule.client_lost(1));
  EXPECT_EQ(clients.deliver(2), Sends{assign(2, {7})}) << "lost blocks come before the queue";
  EXPECT_EQ(clients.deliver(2), Sends{assign(2, {8})});
  EXPECT_EQ(clients.deliver(2), Sends{assign(2, {9})});
}

TEST(BlockScheduler, LossOfAClientWithoutBlocksSendsNothing) {
  BlockScheduler schedule(1, twelve_blocks());
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  EXPECT_EQ(schedule.client_lost(99), Sends{});  // never ready: still in the scene transfer
  EXPECT_FALSE(schedule.stranded());
}

TEST(BlockScheduler, BlocksWithNobodyLeftWaitForTheNextReadyClient) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1};
  clients.apply(schedule.start(ready));
  clients.deliver(1);  // 0 in; 1 holds 1 2
  EXPECT_EQ(schedule.client_lost(1), Sends{});
  EXPECT_TRUE(schedule.stranded());
  EXPECT_EQ(schedule.client_ready(5), (Sends{render(5), assign(5, {1, 2})}));
}

// ---- backups: the end of a queued frame ----

// A straggler whose results never come: once the queue is empty, the
// others take copies of its blocks, and the frame completes without it.
TEST(BlockScheduler, AStragglersBlocksAreBackedUpOnceTheQueueIsEmpty) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2, 9};  // 9: the straggler, holds 4 5
  clients.apply(schedule.start(ready));
  Sends all;
  while (!schedule.complete()) {
    const uint64_t fast = clients.held(1).size() >= clients.held(2).size() ? 1 : 2;
    ASSERT_FALSE(clients.held(fast).empty()) << "a fast client ran dry before the frame was done";
    const Sends sends = clients.deliver(fast);
    all.insert(all.end(), sends.begin(), sends.end());
  }
  // Its blocks were taken from it as the copies came in.
  EXPECT_NE(std::find(all.begin(), all.end(), cancel(9, {4})), all.end());
  EXPECT_NE(std::find(all.begin(), all.end(), cancel(9, {5})), all.end());
  EXPECT_TRUE(clients.held(9).empty());
  EXPECT_EQ(clients.times_assigned(4), 2);
  EXPECT_EQ(clients.times_assigned(0), 1) << "only blocks that were not in came twice";
}

TEST(BlockScheduler, ABackupIsTheLastBlockOfTheBusiestClientThenTheOldest) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2, 3};
  clients.apply(schedule.start(ready));            // 1: 0 1, 2: 2 3, 3: 4 5
  for (int i = 0; i < 3; ++i) clients.deliver(2);  // 2: 7 8 (queue: 9 10 11)
  for (int i = 0; i < 3; ++i) clients.deliver(1);  // 1: 10 11 (queue empty)
  ASSERT_EQ(schedule.held_by(3), (Blocks{4, 5}));
  // 2 and 3 hold two each: client 3's were given out first.
  EXPECT_EQ(clients.deliver(1), Sends{assign(1, {5})});
  // Now 2 has more that only it would do (7 8) than 3 (4).
  EXPECT_EQ(clients.deliver(1), Sends{assign(1, {8})});
}

TEST(BlockScheduler, TheFirstCopyIsTakenAndTheOtherIsCancelled) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));
  while (clients.times_assigned(11) == 0) clients.deliver(1);  // the queue is empty; 1: 10 11
  const Sends sends = clients.deliver(1);  // 1 takes a copy of 2's last block (2: 2 3)
  ASSERT_EQ(sends, Sends{assign(1, {3})});
  // The straggler's own copy comes first: the backup is cancelled.
  const BlockScheduler::Outcome outcome = schedule.block_received(2, 3);
  EXPECT_EQ(outcome.receipt, Receipt::kAccepted);
  EXPECT_EQ(outcome.sends.front(), cancel(1, {3}));
  EXPECT_EQ(schedule.block_received(1, 3).receipt, Receipt::kRepeat) << "the CANCEL crossed it";
}

TEST(BlockScheduler, ABlockHasAtMostOneBackup) {
  BlockScheduler schedule(1, twelve_blocks());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2, 3};
  clients.apply(schedule.start(ready));  // 3 never delivers
  while (clients.times_assigned(11) == 0) clients.deliver(clients.held(1).size() > 1 ? 1 : 2);
  for (int i = 0; i < 6 && !schedule.complete(); ++i) {
    clients.deliver(clients.held(1).empty() ? 2 : 1);
  }
  for (uint32_t b = 0; b < 12; ++b) EXPECT_LE(clients.times_assigned(b), 2) << "block " << b;
}

// ---- a time limit: dealt out whole ----

TEST(BlockScheduler, ATimedFrameIsDealtOutWholeInInterleavedShares) {
  BlockScheduler schedule(1, twelve_timed_blocks());
  EXPECT_TRUE(schedule.timed());
  const std::vector<uint64_t> ready = {1, 2, 3};
  EXPECT_EQ(schedule.start(ready),
            (Sends{render(1), assign(1, {0, 3, 6, 9}), render(2), assign(2, {1, 4, 7, 10}),
                   render(3), assign(3, {2, 5, 8, 11})}));
  // Its clients send everything at the limit: a result brings nothing more.
  EXPECT_EQ(schedule.block_received(1, 0).sends, Sends{});
}

TEST(BlockScheduler, ATimedLostClientsUnreceivedBlocksAreDealtOverEverySurvivor) {
  BlockScheduler schedule(1, twelve_timed_blocks());
  const std::vector<uint64_t> ready = {1, 2, 3};
  schedule.start(ready);
  ASSERT_EQ(schedule.block_received(2, 4).receipt, Receipt::kAccepted);  // converged early
  EXPECT_EQ(schedule.client_lost(2), (Sends{assign(1, {1, 10}), assign(3, {7})}));
  EXPECT_EQ(schedule.block_received(3, 7).receipt, Receipt::kAccepted);
}

TEST(BlockScheduler, ATimedJoinerTakesItsShareWhileHalfTheLimitIsLeft) {
  BlockScheduler schedule(1, twelve_timed_blocks(10.0));
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);  // 1: 0 2 4 6 8 10, 2: 1 3 5 7 9 11
  ASSERT_EQ(schedule.block_received(2, 1).receipt, Receipt::kAccepted);
  // A third of what each holds, from its end, moves to the joiner.
  EXPECT_EQ(schedule.client_ready(3, 4.0),
            (Sends{cancel(1, {8, 10}), cancel(2, {11}), render(3), assign(3, {8, 10, 11})}));
  EXPECT_EQ(schedule.held_by(1), (Blocks{0, 2, 4, 6}));
  // A copy the old holder had sent already still counts.
  EXPECT_EQ(schedule.block_received(1, 10).receipt, Receipt::kAccepted);
  // Past half the limit, taking blocks would cost them more than it adds.
  EXPECT_EQ(schedule.client_ready(4, 6.0), Sends{});
}

TEST(BlockScheduler, ATimedJoinerTakesWhatNobodyHolds) {
  BlockScheduler schedule(1, twelve_timed_blocks(10.0));
  const std::vector<uint64_t> ready = {1};
  schedule.start(ready);
  ASSERT_EQ(schedule.block_received(1, 5).receipt, Receipt::kAccepted);
  EXPECT_EQ(schedule.client_lost(1), Sends{});
  EXPECT_TRUE(schedule.stranded());
  EXPECT_EQ(schedule.client_ready(2, 9.0),
            (Sends{render(2), assign(2, {0, 1, 2, 3, 4, 6, 7, 8, 9, 10, 11})}));
}

TEST(BlockScheduler, AnOverdueTimedFrameBacksUpWhatIsOwedAtTheClientsThatOweNothing) {
  BlockScheduler schedule(1, twelve_timed_blocks(1.0));
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2, 3};
  clients.apply(schedule.start(ready));            // 1: 0 3 6 9, 2: 1 4 7 10, 3: 2 5 8 11
  for (int i = 0; i < 4; ++i) clients.deliver(1);  // at the limit, over a fast link
  clients.deliver(2);                              // a slow link: one result so far
  // 3 has sent nothing yet. Overdue: 2's and 3's owed blocks go round robin to 1,
  // the one client that owes nothing.
  const std::vector<uint64_t> slow = {2, 3};
  EXPECT_EQ(clients.apply(schedule.overdue(slow)), (Sends{assign(1, {2, 4, 5, 7, 8, 10, 11})}));
  EXPECT_EQ(schedule.overdue_blocks(), 7u);
  EXPECT_EQ(schedule.overdue(slow), Sends{}) << "once";
  // 1's copy comes first: the slow holder is told to drop its own.
  EXPECT_EQ(schedule.block_received(1, 2).sends, (Sends{cancel(3, {2})}));
  // The slow holder's copy comes first: 1 drops its backup.
  EXPECT_EQ(schedule.block_received(2, 4).sends, (Sends{cancel(1, {4})}));
  // A copy already on its way when the CANCEL went out counts once.
  EXPECT_EQ(schedule.block_received(3, 2).receipt, Receipt::kRepeat);
}

TEST(BlockScheduler, PastTheOverdueMarkAClientThatDeliversItsLastBlockBacksUpTheRest) {
  BlockScheduler schedule(1, twelve_timed_blocks(1.0));
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));  // 1: 0 2 4 6 8 10, 2: 1 3 5 7 9 11
  const std::vector<uint64_t> slow = {2};
  EXPECT_EQ(schedule.overdue(slow), Sends{}) << "nobody is idle yet";
  for (int i = 0; i < 5; ++i) clients.deliver(1);
  EXPECT_EQ(clients.deliver(1), (Sends{assign(1, {1, 3, 5, 7, 9, 11})}));
}

TEST(BlockScheduler, AClientWhoseTimedShareSettlesEarlyTakesAShareOfTheOthers) {
  BlockScheduler schedule(1, twelve_timed_blocks(10.0));
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));  // 1: 0 2 4 6 8 10, 2: 1 3 5 7 9 11
  for (uint32_t b : {0u, 2u, 4u, 6u, 8u}) {
    EXPECT_EQ(schedule.block_received(1, b, 3.0).sends, Sends{});
  }
  // Its last block, 3 s into a 10 s frame: it takes the last half of 2's.
  EXPECT_EQ(schedule.block_received(1, 10, 3.0).sends,
            (Sends{cancel(2, {7, 9, 11}), assign(1, {7, 9, 11})}));
  EXPECT_EQ(schedule.held_by(2), (Blocks{1, 3, 5}));
}

TEST(BlockScheduler, PastHalfTheLimitASettledClientTakesNothing) {
  BlockScheduler schedule(1, twelve_timed_blocks(10.0));
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  for (uint32_t b : {0u, 2u, 4u, 6u, 8u}) schedule.block_received(1, b, 6.0);
  EXPECT_EQ(schedule.block_received(1, 10, 6.0).sends, Sends{});
  EXPECT_EQ(schedule.held_by(2), (Blocks{1, 3, 5, 7, 9, 11}));
}

TEST(BlockScheduler, AnOverdueFrameBacksUpOnlyTheSlowClientsBlocks) {
  BlockScheduler schedule(1, twelve_timed_blocks(1.0));
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2, 3};
  clients.apply(schedule.start(ready));  // 1: 0 3 6 9, 2: 1 4 7 10, 3: 2 5 8 11
  for (int i = 0; i < 4; ++i) clients.deliver(1);
  clients.deliver(2);  // 2 delivers at 1's pace, 3 not at all
  const std::vector<uint64_t> slow = {3};
  EXPECT_EQ(clients.apply(schedule.overdue(slow)), (Sends{assign(1, {2, 5, 8, 11})}));
  // 2 finishing later takes nothing: 3's blocks have their backups.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(clients.deliver(2), Sends{});
}

TEST(BlockScheduler, OnlyATimedFrameIsEverOverdue) {
  BlockScheduler schedule(1, twelve_blocks());
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  const std::vector<uint64_t> slow = {2};
  EXPECT_EQ(schedule.overdue(slow), Sends{});
  EXPECT_EQ(schedule.overdue_blocks(), 0u);
}

// ---- pilots and minima ----

TEST(BlockScheduler, BeforeMinimaAPilotBringsTheNextBlockToPilot) {
  BlockScheduler schedule(1, twelve_adaptive_blocks(PilotMethod::kSnr));
  ASSERT_TRUE(schedule.wants_pilots());
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));  // 1: 0 1, 2: 2 3
  // Block 0 waits for MINIMA with client 1, which takes another to pilot.
  EXPECT_EQ(clients.pilot(1, 0.5), Sends{assign(1, {4})});
  EXPECT_EQ(schedule.held_by(1), (Blocks{0, 1, 4}));
}

TEST(BlockScheduler, MinimaGoToEveryHolderOnceEveryPilotIsIn) {
  BlockScheduler schedule(3, twelve_adaptive_blocks(PilotMethod::kContrast));
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);  // 1: 0 1, 2: 2 3
  const std::vector<double> metrics = {0.1, 0.8, 0.05, 0.4, 0.0, 0.2, 0.6, 0.3, 0.1, 0.1, 0.2, 0.7};
  // Pilots come in block order; each brings its sender the next block.
  Sends last;
  for (uint32_t block = 0; block < 12; ++block) {
    EXPECT_FALSE(schedule.minima().has_value()) << block;
    const std::vector<uint32_t> ones = schedule.held_by(1);
    const uint64_t client = std::count(ones.begin(), ones.end(), block) > 0 ? 1 : 2;
    const BlockScheduler::Outcome outcome = schedule.pilot_received(client, block, metrics[block]);
    ASSERT_EQ(outcome.receipt, Receipt::kAccepted) << block;
    last = outcome.sends;
  }
  EXPECT_EQ(std::count(last.begin(), last.end(), minima(1)), 1);
  EXPECT_EQ(std::count(last.begin(), last.end(), minima(2)), 1);
  ASSERT_TRUE(schedule.minima().has_value());
  EXPECT_EQ(schedule.minima()->frame, 3u);
  EXPECT_EQ(schedule.minima()->per_block, block_minima(metrics, 64));
  EXPECT_EQ(schedule.minima()->per_block[1], 64u);  // the worst block takes the maximum
}

TEST(BlockScheduler, AJoinerAfterMinimaIsSentThemBeforeItsBlocks) {
  BlockScheduler schedule(1, twelve_adaptive_blocks(PilotMethod::kSnr));
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1};
  clients.apply(schedule.start(ready));
  for (int i = 0; i < 12; ++i) clients.pilot(1, 0.25);
  ASSERT_TRUE(schedule.minima().has_value());
  ASSERT_EQ(schedule.held_by(1).size(), 12u);  // it keeps what it piloted
  // The queue is empty: the joiner backs up client 1's last block.
  EXPECT_EQ(clients.apply(schedule.client_ready(2)),
            (Sends{render(2), minima(2), assign(2, {10, 11})}));
}

TEST(BlockScheduler, ALostClientsPilotedBlocksWaitForMinimaThenGoOut) {
  BlockScheduler schedule(1, twelve_adaptive_blocks(PilotMethod::kSnr));
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));    // 1: 0 1, 2: 2 3
  clients.pilot(2, 0.5);                   // 2 piloted block 2; takes 4
  clients.apply(schedule.client_lost(2));  // 2 (piloted) and 3, 4 go back
  // Before MINIMA only unpiloted blocks are work: 3 and 4, not 2 (alone,
  // client 1 tops up to a quarter of the 12 blocks not yet in).
  EXPECT_EQ(clients.pilot(1, 0.5), Sends{assign(1, {3, 4})});
  EXPECT_EQ(clients.pilot(1, 0.5), Sends{});
  Sends last;
  while (!schedule.minima()) last = clients.pilot(1, 0.5);
  EXPECT_EQ(clients.times_assigned(2), 1) << "not yet given out again";
  // With MINIMA, block 2 is work again, for whoever asks.
  EXPECT_EQ(clients.apply(schedule.client_ready(3)),
            (Sends{render(3), minima(3), assign(3, {2, 11})}));
}

TEST(BlockScheduler, APilotFromABackupCancelsTheOtherCopy) {
  BlockScheduler schedule(1, twelve_adaptive_blocks(PilotMethod::kSnr));
  Clients clients(schedule);
  const std::vector<uint64_t> ready = {1, 2};
  clients.apply(schedule.start(ready));  // 1: 0 1, 2: 2 3
  // 1 pilots everything in the queue, then takes copies of 2's blocks.
  while (std::count(clients.held(1).begin(), clients.held(1).end(), 3) == 0) {
    clients.pilot(1, 0.5);
  }
  clients.pilot(1, 0.5);                      // block 11
  const Sends sends = clients.pilot(1, 0.5);  // block 3, the copy
  EXPECT_EQ(sends.front(), cancel(2, {3}));
}

TEST(BlockScheduler, RepeatedPilotKeepsTheFirstMetricAndDoesNotCount) {
  BlockScheduler schedule(1, twelve_adaptive_blocks(PilotMethod::kSnr));
  const std::vector<uint64_t> ready = {1};
  schedule.start(ready);  // 1: 0 1
  ASSERT_EQ(schedule.pilot_received(1, 0, 1.0).receipt, Receipt::kAccepted);
  EXPECT_EQ(schedule.pilot_received(1, 0, 0.01).receipt, Receipt::kRepeat);
}

TEST(BlockScheduler, PilotOfABlockNotGivenIsRefused) {
  BlockScheduler schedule(1, twelve_adaptive_blocks(PilotMethod::kSnr));
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  EXPECT_EQ(schedule.pilot_received(1, 2, 0.5).receipt, Receipt::kNotOwned);
  EXPECT_EQ(schedule.pilot_received(7, 0, 0.5).receipt, Receipt::kNotOwned);
  EXPECT_EQ(schedule.pilot_received(2, 2, 0.5).receipt, Receipt::kAccepted);
}

TEST(BlockScheduler, FrameWithoutBlockMinimaWantsNoPilots) {
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kInterval, PilotMethod::kHalfBuffer}) {
    BlockScheduler schedule(1, twelve_adaptive_blocks(method));
    const std::vector<uint64_t> ready = {1};
    schedule.start(ready);
    EXPECT_FALSE(schedule.wants_pilots()) << pilot_method_name(method);
    EXPECT_EQ(schedule.pilot_received(1, 0, 0.5).receipt, Receipt::kNotOwned);
  }
  // At 4 spp the pilot takes every sample: the method is off, and so is its round trip.
  RenderParams few = twelve_adaptive_blocks(PilotMethod::kSnr);
  few.spp = 4;
  BlockScheduler schedule(1, few);
  EXPECT_EQ(schedule.params().pilot, PilotMethod::kOff);
  EXPECT_FALSE(schedule.wants_pilots());
}

}  // namespace
}  // namespace dtracer
