#include "client/net/outgoing_batch.h"

#include <gtest/gtest.h>

namespace dtracer {
namespace {

using Clock = OutgoingBatch::Clock;
using protocol::Code;
using protocol::Message;

Message block_of(size_t bytes, char fill = 'x') {
  return Message{Code::kBlock, {"1", "0", "1"}, std::string(bytes, fill)};
}

TEST(OutgoingBatch, AnEmptyBatchIsNeverDue) {
  OutgoingBatch batch;
  const Clock::time_point t0 = Clock::now();
  EXPECT_TRUE(batch.empty());
  EXPECT_FALSE(batch.due(t0));
  EXPECT_FALSE(batch.due(t0 + std::chrono::hours(1)));
}

TEST(OutgoingBatch, SmallResultsWaitUntilTheyFillTheBatch) {
  OutgoingBatch batch;
  const Clock::time_point t0 = Clock::now();
  const size_t block = 12 << 10;  // a 32x32 block at 1 spp: 12 KiB
  size_t held = 0;
  while (held + block < OutgoingBatch::kFullBytes) {
    batch.add(block_of(block), t0);
    held += block;
    EXPECT_FALSE(batch.due(t0)) << held << " bytes";
  }
  batch.add(block_of(block), t0);
  EXPECT_TRUE(batch.due(t0));
  EXPECT_EQ(batch.take().size(), OutgoingBatch::kFullBytes / block + 1);
}

TEST(OutgoingBatch, AResultWaitsNoLongerThanTheMaximumWait) {
  OutgoingBatch batch;
  const Clock::time_point t0 = Clock::now();
  batch.add(block_of(100), t0);
  batch.add(block_of(100), t0 + OutgoingBatch::kMaxWait / 2);
  EXPECT_FALSE(batch.due(t0 + OutgoingBatch::kMaxWait - Clock::duration(1)));
  // Counted from the oldest result, not the newest.
  EXPECT_TRUE(batch.due(t0 + OutgoingBatch::kMaxWait));
}

TEST(OutgoingBatch, TakingStartsTheWaitAndTheBytesAfresh) {
  OutgoingBatch batch;
  const Clock::time_point t0 = Clock::now();
  batch.add(block_of(OutgoingBatch::kFullBytes), t0);
  ASSERT_TRUE(batch.due(t0));
  EXPECT_EQ(batch.take().size(), 1u);
  EXPECT_TRUE(batch.empty());
  EXPECT_FALSE(batch.due(t0 + OutgoingBatch::kMaxWait));
  const Clock::time_point t1 = t0 + std::chrono::seconds(5);
  batch.add(block_of(100), t1);
  EXPECT_FALSE(batch.due(t1));  // neither the old bytes nor the old clock count
  EXPECT_TRUE(batch.due(t1 + OutgoingBatch::kMaxWait));
}

TEST(OutgoingBatch, MessagesLeaveInTheOrderTheyCame) {
  OutgoingBatch batch;
  const Clock::time_point t0 = Clock::now();
  batch.add(block_of(10, 'a'), t0);
  batch.add(Message{Code::kDone, {"7"}, {}}, t0);
  batch.add(block_of(10, 'b'), t0);
  const std::vector<Message> taken = batch.take();
  ASSERT_EQ(taken.size(), 3u);
  EXPECT_EQ(taken[0].payload, std::string(10, 'a'));
  EXPECT_EQ(taken[1].code, Code::kDone);
  EXPECT_EQ(taken[2].payload, std::string(10, 'b'));
}

}  // namespace
}  // namespace dtracer
