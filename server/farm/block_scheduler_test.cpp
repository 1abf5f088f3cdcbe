// The farm's scheduling decisions, as events in and sends out: no socket, no
// thread, no clock. The farm tests (tests/farm/) run the same decisions over TCP.
#include "server/farm/block_scheduler.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/adaptive/adaptive.h"

namespace dtracer {
namespace {

using Send = BlockScheduler::Send;
using Sends = std::vector<Send>;
using Receipt = BlockScheduler::Receipt;

Send render(uint64_t client, uint32_t rank) { return {Send::What::kRender, client, rank}; }
Send minima(uint64_t client) { return {Send::What::kMinima, client}; }

// 8 x 4 pixels in 2 x 2 blocks: 4 columns, 2 rows, 8 blocks.
RenderParams eight_blocks() {
  RenderParams params;
  params.width = 8;
  params.height = 4;
  params.block_width = 2;
  params.block_height = 2;
  params.spp = 16;
  return params;
}

RenderParams eight_adaptive_blocks(PilotMethod method) {
  RenderParams params = eight_blocks();
  params.spp = 64;  // above 4, so the method is not turned off
  params.pilot = method;
  return params;
}

// Every block b with b mod N == rank gets delivered by `client`.
void deliver_rank(BlockScheduler& schedule, uint64_t client, uint32_t rank, uint32_t n) {
  for (uint32_t block = rank; block < schedule.grid().block_count(); block += n) {
    ASSERT_EQ(schedule.block_received(client, block), Receipt::kAccepted) << "block " << block;
  }
}

// ---- b mod N ----

TEST(BlockScheduler, ModGivesEveryReadyClientOneRankInIdOrder) {
  BlockScheduler schedule(5, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {3, 7, 9};
  EXPECT_EQ(schedule.start(ready), (Sends{render(3, 0), render(7, 1), render(9, 2)}));
  EXPECT_FALSE(schedule.dynamic());
  const protocol::RenderJob job = schedule.job(1);
  EXPECT_EQ(job.frame, 5u);
  EXPECT_EQ(job.client_count, 3u);
  EXPECT_EQ(job.rank, 1u);
  EXPECT_EQ(job.params.width, 8u);
  EXPECT_EQ(job.params.spp, 16u);
}

TEST(BlockScheduler, ModAcceptsABlockOnlyFromTheClientWhoseRankCoversIt) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {3, 7, 9};
  schedule.start(ready);
  EXPECT_EQ(schedule.block_received(7, 1), Receipt::kAccepted);
  EXPECT_EQ(schedule.block_received(7, 4), Receipt::kAccepted);  // 4 mod 3 == 1
  EXPECT_EQ(schedule.block_received(7, 0), Receipt::kNotOwned);  // rank 0's: client 3
  EXPECT_EQ(schedule.block_received(3, 5), Receipt::kNotOwned);  // rank 2's: client 9
  EXPECT_EQ(schedule.block_received(42, 2), Receipt::kNotOwned);  // no client of this frame
  EXPECT_EQ(schedule.block_received(3, 8), Receipt::kNotOwned);   // beyond the grid
}

TEST(BlockScheduler, RepeatedBlockIsDroppedAndCountsOnce) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1};
  schedule.start(ready);
  for (uint32_t block = 0; block < 7; ++block) schedule.block_received(1, block);
  EXPECT_EQ(schedule.block_received(1, 6), Receipt::kRepeat);
  EXPECT_FALSE(schedule.complete());  // the repeat did not stand in for block 7
  EXPECT_EQ(schedule.block_received(1, 7), Receipt::kAccepted);
  EXPECT_TRUE(schedule.complete());
  EXPECT_EQ(schedule.block_received(1, 7), Receipt::kRepeat);
}

TEST(BlockScheduler, FrameIsCompleteOnceEveryRankIsDelivered) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2, 3};
  schedule.start(ready);
  deliver_rank(schedule, 1, 0, 3);
  deliver_rank(schedule, 3, 2, 3);
  EXPECT_FALSE(schedule.complete());
  deliver_rank(schedule, 2, 1, 3);
  EXPECT_TRUE(schedule.complete());
}

TEST(BlockScheduler, DoneUnderModHandsOutNothing) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  deliver_rank(schedule, 1, 0, 2);
  EXPECT_EQ(schedule.done_received(1), Sends{});
}

TEST(BlockScheduler, WithNoClientReadyTheFirstReadyOneTakesTheWholeFrame) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  EXPECT_EQ(schedule.start({}), Sends{});
  EXPECT_EQ(schedule.client_ready(4), Sends{render(4, 0)});
  EXPECT_EQ(schedule.job(0).client_count, 1u);
  EXPECT_EQ(schedule.client_ready(5), Sends{});  // N is fixed: 5 is a late joiner
  deliver_rank(schedule, 4, 0, 1);
  EXPECT_TRUE(schedule.complete());
}

TEST(BlockScheduler, LateJoinerUnderModGetsNoBlocksOfTheCurrentFrame) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  EXPECT_EQ(schedule.client_ready(3), Sends{});
  EXPECT_EQ(schedule.job(0).client_count, 2u);
  EXPECT_EQ(schedule.block_received(3, 0), Receipt::kNotOwned);
  EXPECT_EQ(schedule.done_received(3), Sends{});
}

// ---- a lost client ----

TEST(BlockScheduler, LostClientsRankGoesToTheFirstSurvivorWithNUnchanged) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2, 3};
  schedule.start(ready);
  EXPECT_EQ(schedule.client_lost(2), Sends{render(1, 1)});
  EXPECT_EQ(schedule.job(1).client_count, 3u);  // same N: the survivor renders blocks 1, 4, 7
  EXPECT_EQ(schedule.block_received(1, 4), Receipt::kAccepted);
  EXPECT_EQ(schedule.block_received(2, 7), Receipt::kNotOwned);  // gone with its connection
}

TEST(BlockScheduler, LateJoinerIsASurvivorThatTakesALostRank) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1};
  schedule.start(ready);
  schedule.client_ready(2);
  EXPECT_EQ(schedule.client_lost(1), Sends{render(2, 0)});
  deliver_rank(schedule, 2, 0, 1);
  EXPECT_TRUE(schedule.complete());
}

TEST(BlockScheduler, LostClientsRanksGoRoundRobinOverTheSurvivorsInIdOrder) {
  // Under the work queue client 2 holds ranks 1 and 4 (two each to start).
  BlockScheduler schedule(1, eight_blocks(), Balance::kDynamic);
  const std::vector<uint64_t> ready = {1, 2, 3};
  schedule.start(ready);
  EXPECT_EQ(schedule.client_lost(2), (Sends{render(1, 1), render(3, 4)}));
  // Reassigned, not put back in the queue: the next DONE takes rank 6.
  EXPECT_EQ(schedule.done_received(1), Sends{render(1, 6)});
}

TEST(BlockScheduler, ReassignedRankIsSentWholeAndItsReceivedBlocksComeBackAsRepeats) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  // Client 2 (rank 1: blocks 1, 3, 5, 7) delivers two of its four, then is lost.
  ASSERT_EQ(schedule.block_received(2, 1), Receipt::kAccepted);
  ASSERT_EQ(schedule.block_received(2, 3), Receipt::kAccepted);
  // A RENDER names a rank, not blocks: the survivor is told the whole rank again.
  EXPECT_EQ(schedule.client_lost(2), Sends{render(1, 1)});
  EXPECT_EQ(schedule.block_received(1, 1), Receipt::kRepeat);
  EXPECT_EQ(schedule.block_received(1, 3), Receipt::kRepeat);
  EXPECT_EQ(schedule.block_received(1, 5), Receipt::kAccepted);
  EXPECT_EQ(schedule.block_received(1, 7), Receipt::kAccepted);
  EXPECT_FALSE(schedule.complete());
  deliver_rank(schedule, 1, 0, 2);
  EXPECT_TRUE(schedule.complete());
}

TEST(BlockScheduler, FinishedRankOfALostClientIsReassignedToo) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  deliver_rank(schedule, 2, 1, 2);
  EXPECT_EQ(schedule.client_lost(2), Sends{render(1, 1)});
}

TEST(BlockScheduler, LossOfAClientWithoutRanksSendsNothing) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  schedule.client_ready(3);
  EXPECT_EQ(schedule.client_lost(3), Sends{});
  EXPECT_EQ(schedule.client_lost(99), Sends{});  // never ready: still in the scene transfer
  EXPECT_FALSE(schedule.has_orphans());
}

TEST(BlockScheduler, RanksWithNobodyLeftWaitForTheNextReadyClient) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  EXPECT_EQ(schedule.client_lost(1), Sends{render(2, 0)});
  EXPECT_FALSE(schedule.has_orphans());
  EXPECT_EQ(schedule.client_lost(2), Sends{});
  EXPECT_TRUE(schedule.has_orphans());
  EXPECT_EQ(schedule.client_ready(5), (Sends{render(5, 0), render(5, 1)}));
  EXPECT_FALSE(schedule.has_orphans());
  EXPECT_EQ(schedule.job(0).client_count, 2u);
  EXPECT_EQ(schedule.client_ready(6), Sends{});  // nothing orphaned any more
}

// ---- the work queue ----

TEST(BlockScheduler, DynamicMakesEveryBlockARankAndHandsOutTwoEach) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kDynamic);
  EXPECT_TRUE(schedule.dynamic());
  const std::vector<uint64_t> ready = {1, 2};
  EXPECT_EQ(schedule.start(ready), (Sends{render(1, 0), render(2, 1), render(1, 2), render(2, 3)}));
  EXPECT_EQ(schedule.job(3).client_count, 8u);
  EXPECT_EQ(schedule.block_received(2, 3), Receipt::kAccepted);
  EXPECT_EQ(schedule.block_received(2, 2), Receipt::kNotOwned);  // client 1's rank
}

TEST(BlockScheduler, DynamicQueueGivesTheNextBlockWithEachDoneUntilItIsEmpty) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kDynamic);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);  // ranks 0..3
  EXPECT_EQ(schedule.done_received(2), Sends{render(2, 4)});
  EXPECT_EQ(schedule.done_received(2), Sends{render(2, 5)});
  EXPECT_EQ(schedule.done_received(1), Sends{render(1, 6)});
  EXPECT_EQ(schedule.done_received(2), Sends{render(2, 7)});
  EXPECT_EQ(schedule.done_received(1), Sends{});
  EXPECT_EQ(schedule.done_received(2), Sends{});
  for (uint32_t block : {1u, 3u, 4u, 5u, 7u}) {
    EXPECT_EQ(schedule.block_received(2, block), Receipt::kAccepted) << block;
  }
  for (uint32_t block : {0u, 2u, 6u}) {
    EXPECT_EQ(schedule.block_received(1, block), Receipt::kAccepted) << block;
  }
  EXPECT_TRUE(schedule.complete());
}

TEST(BlockScheduler, DynamicLateJoinerTakesTwoBlocksFromTheQueueAtOnce) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kDynamic);
  const std::vector<uint64_t> ready = {1};
  schedule.start(ready);  // ranks 0, 1
  EXPECT_EQ(schedule.client_ready(2), (Sends{render(2, 2), render(2, 3)}));
  EXPECT_EQ(schedule.done_received(1), Sends{render(1, 4)});
}

TEST(BlockScheduler, DynamicLateJoinerTakesOrphansBeforeTheQueue) {
  BlockScheduler schedule(1, eight_blocks(), Balance::kDynamic);
  const std::vector<uint64_t> ready = {1};
  schedule.start(ready);  // ranks 0, 1
  EXPECT_EQ(schedule.client_lost(1), Sends{});
  EXPECT_EQ(schedule.client_ready(2),
            (Sends{render(2, 0), render(2, 1), render(2, 2), render(2, 3)}));
}

TEST(BlockScheduler, WorkQueueIsOnlyForFixedSamplingWithoutATimeLimit) {
  EXPECT_FALSE(BlockScheduler(1, eight_blocks(), Balance::kMod).dynamic());
  EXPECT_FALSE(BlockScheduler(1, eight_adaptive_blocks(PilotMethod::kContrast), Balance::kDynamic)
                   .dynamic());
  EXPECT_FALSE(BlockScheduler(1, eight_adaptive_blocks(PilotMethod::kInterval), Balance::kDynamic)
                   .dynamic());
  RenderParams timed = eight_blocks();
  timed.time_limit = 2.0;
  EXPECT_FALSE(BlockScheduler(1, timed, Balance::kDynamic).dynamic());
  // At 4 spp the pilot takes every sample: the method is off, and so is its round trip.
  RenderParams few = eight_adaptive_blocks(PilotMethod::kSnr);
  few.spp = 4;
  BlockScheduler schedule(1, few, Balance::kDynamic);
  EXPECT_TRUE(schedule.dynamic());
  EXPECT_EQ(schedule.params().pilot, PilotMethod::kOff);
  EXPECT_FALSE(schedule.wants_pilots());
}

TEST(BlockScheduler, AdaptiveFrameWithDynamicBalanceGoesByMod) {
  BlockScheduler schedule(1, eight_adaptive_blocks(PilotMethod::kSnr), Balance::kDynamic);
  const std::vector<uint64_t> ready = {1, 2};
  EXPECT_EQ(schedule.start(ready), (Sends{render(1, 0), render(2, 1)}));
  EXPECT_EQ(schedule.job(0).client_count, 2u);
  EXPECT_EQ(schedule.done_received(1), Sends{});
}

// ---- pilots and minima ----

TEST(BlockScheduler, MinimaGoToEveryRankHolderOnceEveryBlocksPilotIsIn) {
  BlockScheduler schedule(3, eight_adaptive_blocks(PilotMethod::kContrast), Balance::kMod);
  ASSERT_TRUE(schedule.wants_pilots());
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  schedule.client_ready(3);  // a late joiner holds no rank: it is not sent MINIMA
  const std::vector<double> metrics = {0.1, 0.8, 0.05, 0.4, 0.0, 0.2, 0.6, 0.3};
  for (uint32_t block = 0; block + 1 < metrics.size(); ++block) {
    const auto [receipt, sends] = schedule.pilot_received(1 + block % 2, block, metrics[block]);
    EXPECT_EQ(receipt, Receipt::kAccepted) << block;
    EXPECT_EQ(sends, Sends{}) << block;
    EXPECT_FALSE(schedule.minima().has_value()) << block;
  }
  const auto [receipt, sends] = schedule.pilot_received(2, 7, metrics[7]);
  EXPECT_EQ(receipt, Receipt::kAccepted);
  EXPECT_EQ(sends, (Sends{minima(1), minima(2)}));
  ASSERT_TRUE(schedule.minima().has_value());
  EXPECT_EQ(schedule.minima()->frame, 3u);
  EXPECT_EQ(schedule.minima()->per_block, block_minima(metrics, 64));
  EXPECT_EQ(schedule.minima()->per_block[1], 64u);  // the worst block takes the maximum
}

TEST(BlockScheduler, RepeatedPilotKeepsTheFirstMetricAndDoesNotCount) {
  BlockScheduler schedule(1, eight_adaptive_blocks(PilotMethod::kSnr), Balance::kMod);
  const std::vector<uint64_t> ready = {1};
  schedule.start(ready);
  std::vector<double> metrics(8, 0.25);
  metrics[0] = 1.0;
  ASSERT_EQ(schedule.pilot_received(1, 0, 1.0).receipt, Receipt::kAccepted);
  EXPECT_EQ(schedule.pilot_received(1, 0, 0.01).receipt, Receipt::kRepeat);
  for (uint32_t block = 1; block < 7; ++block) schedule.pilot_received(1, block, metrics[block]);
  EXPECT_FALSE(schedule.minima().has_value());  // the repeat did not stand in for block 7
  EXPECT_EQ(schedule.pilot_received(1, 7, metrics[7]).sends, Sends{minima(1)});
  EXPECT_EQ(schedule.minima()->per_block, block_minima(metrics, 64));
  EXPECT_EQ(schedule.pilot_received(1, 7, 0.5).receipt, Receipt::kRepeat);
}

TEST(BlockScheduler, PilotOfAnotherClientsBlockIsRefused) {
  BlockScheduler schedule(1, eight_adaptive_blocks(PilotMethod::kSnr), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  EXPECT_EQ(schedule.pilot_received(1, 1, 0.5).receipt, Receipt::kNotOwned);
  EXPECT_EQ(schedule.pilot_received(7, 0, 0.5).receipt, Receipt::kNotOwned);
  EXPECT_EQ(schedule.pilot_received(2, 1, 0.5).receipt, Receipt::kAccepted);
}

TEST(BlockScheduler, FrameWithoutBlockMinimaWantsNoPilots) {
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kInterval, PilotMethod::kHalfBuffer}) {
    BlockScheduler schedule(1, eight_adaptive_blocks(method), Balance::kMod);
    const std::vector<uint64_t> ready = {1};
    schedule.start(ready);
    EXPECT_FALSE(schedule.wants_pilots()) << pilot_method_name(method);
    EXPECT_EQ(schedule.pilot_received(1, 0, 0.5).receipt, Receipt::kNotOwned);
  }
}

TEST(BlockScheduler, RankTakenOverAfterMinimaIsFollowedByMinima) {
  BlockScheduler schedule(1, eight_adaptive_blocks(PilotMethod::kContrast), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2};
  schedule.start(ready);
  for (uint32_t block = 0; block < 8; ++block) schedule.pilot_received(1 + block % 2, block, 0.5);
  ASSERT_TRUE(schedule.minima().has_value());
  EXPECT_EQ(schedule.client_lost(2), (Sends{render(1, 1), minima(1)}));
  // Its repeated pilots change nothing.
  EXPECT_EQ(schedule.pilot_received(1, 1, 0.9).receipt, Receipt::kRepeat);
}

TEST(BlockScheduler, RankTakenOverBeforeMinimaGetsThemWithTheOthers) {
  BlockScheduler schedule(1, eight_adaptive_blocks(PilotMethod::kContrast), Balance::kMod);
  const std::vector<uint64_t> ready = {1, 2, 3};
  schedule.start(ready);
  schedule.pilot_received(2, 1, 0.5);
  EXPECT_EQ(schedule.client_lost(2), Sends{render(1, 1)});  // no MINIMA yet
  Sends last;
  for (uint32_t block = 0; block < 8; ++block) {
    const uint64_t client = block % 3 == 2 ? 3 : 1;
    last = schedule.pilot_received(client, block, 0.1 * block).sends;
  }
  EXPECT_EQ(last, (Sends{minima(1), minima(3)}));
}

}  // namespace
}  // namespace dtracer
