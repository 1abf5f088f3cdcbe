#include "server/app/background_writer.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace dtracer {
namespace {

TEST(BackgroundWriter, RunsJobsInOrderAndReportsEachOutcome) {
  BackgroundWriter writer;
  std::vector<int> order;  // written by the worker alone, read after wait_idle
  writer.post([&] { order.push_back(1); }, "wrote a");
  writer.post([] { throw std::runtime_error("b: disk full"); }, "wrote b");
  writer.post([&] { order.push_back(3); }, "wrote c");
  writer.wait_idle();
  EXPECT_EQ(order, (std::vector<int>{1, 3}));
  const std::vector<WriteResult> results = writer.take_results();
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[0].message, "wrote a");
  EXPECT_FALSE(results[0].error);
  EXPECT_EQ(results[1].message, "b: disk full");
  EXPECT_TRUE(results[1].error);
  EXPECT_EQ(results[2].message, "wrote c");
  EXPECT_TRUE(writer.take_results().empty());
}

TEST(BackgroundWriter, FinishesEveryPostedJobBeforeItGoes) {
  std::atomic<int> done{0};
  {
    BackgroundWriter writer;
    for (int i = 0; i < 5; ++i) {
      writer.post(
          [&done] {
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
            ++done;
          },
          "");
    }
  }
  EXPECT_EQ(done.load(), 5);
}

// With one job pending at most, post() returns only once the job before it
// has run: however long that job takes (the sleep makes a post that did not
// wait return while it still runs), it is finished when post() returns. (The
// job just posted may have finished too, if this thread was held up.)
TEST(BackgroundWriter, PostWaitsWhileMaxPendingJobsAreQueuedOrRunning) {
  BackgroundWriter writer({.max_pending = 1});
  std::atomic<int> finished{0};
  for (int i = 0; i < 3; ++i) {
    writer.post(
        [&finished] {
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
          ++finished;
        },
        "");
    EXPECT_GE(finished.load(), i) << "post " << i << " returned with an earlier job pending";
  }
  writer.wait_idle();
  EXPECT_EQ(finished.load(), 3);
}

TEST(BackgroundWriter, WorkerRunsAtItsNiceValueAndTheCallerKeepsIts) {
  const int caller = getpriority(PRIO_PROCESS, static_cast<id_t>(gettid()));
  if (caller > 10) GTEST_SKIP() << "the test already runs at nice " << caller;
  BackgroundWriter writer({.nice = 10});
  int worker = -100;
  writer.post([&worker] { worker = getpriority(PRIO_PROCESS, static_cast<id_t>(gettid())); }, "");
  writer.wait_idle();
  EXPECT_EQ(worker, 10);
  EXPECT_EQ(getpriority(PRIO_PROCESS, static_cast<id_t>(gettid())), caller);
}

}  // namespace
}  // namespace dtracer
