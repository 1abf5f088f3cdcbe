#include "server/farm/link.h"

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include "core/util/asio.h"

namespace dtracer {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(SilentTooLong, OnlyAPeerThatOwesAnAnswerIsEverSilent) {
  const Clock::time_point t0{};
  EXPECT_FALSE(silent_too_long(false, t0, t0, t0 + 1h, 1.0));
  EXPECT_TRUE(silent_too_long(true, t0, t0, t0 + 2s, 1.0));
}

// A slow reader keeps taking our bytes: it is not silent while it does.
TEST(SilentTooLong, WriteProgressCountsLikeBytesRead) {
  const Clock::time_point t0{};
  EXPECT_FALSE(silent_too_long(true, t0, t0 + 10s, t0 + 10500ms, 1.0));
  EXPECT_FALSE(silent_too_long(true, t0 + 10s, t0, t0 + 10500ms, 1.0));
  const std::optional<double> silent = silent_too_long(true, t0, t0 + 10s, t0 + 12s, 1.0);
  ASSERT_TRUE(silent);
  EXPECT_DOUBLE_EQ(*silent, 2.0);
}

TEST(SilentTooLong, TheTimeoutItselfIsNotTooLong) {
  const Clock::time_point t0{};
  EXPECT_FALSE(silent_too_long(true, t0, t0, t0 + 1s, 1.0));
}

TEST(SlowDeliverers, UnderAQuarterOfTheFastestFinishedClientOrNothingAtAll) {
  const auto t0 = std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
  const auto at = [&](double s) {
    return t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(s));
  };
  std::map<uint64_t, Delivery> delivered;
  delivered[1] = {2'000'000, at(0.0), at(0.2)};  // done: 10 MB/s
  delivered[2] = {1'000'000, at(0.0), at(0.3)};  // owing, 0.4 s in: 2.5 MB/s, a quarter
  delivered[3] = {200'000, at(0.0), at(0.3)};    // owing: 0.5 MB/s
  delivered[5] = {1'000, at(0.39), at(0.39)};    // done in a burst: counted over 0.1 s
  EXPECT_EQ(slow_deliverers(delivered, {2, 3, 4}, {1, 5}, at(0.4)), (std::vector<uint64_t>{3, 4}))
      << "4 sent nothing";
  EXPECT_TRUE(slow_deliverers(delivered, {2, 3, 4}, {}, at(0.4)).empty()) << "nobody to back up";
}

TEST(UtcTimestamp, Iso8601WithMilliseconds) {
  using namespace std::chrono;
  const system_clock::time_point t = sys_days{year{2026} / 12 / 17} + 17h + 40min + 43s + 123ms;
  EXPECT_EQ(utc_timestamp(t), "2026-12-17T17:40:43.123Z");
  EXPECT_EQ(utc_timestamp(sys_days{year{1970} / 1 / 1} + 5ms), "1970-01-01T00:00:00.005Z");
}

TEST(UnacknowledgedBytes, ZeroOnAFreshSocket) {
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::tcp::acceptor acceptor(io, {asio::ip::make_address("127.0.0.1"), 0});
  asio::ip::tcp::socket client(io), accepted(io);
  client.connect(acceptor.local_endpoint());
  acceptor.accept(accepted);
  const std::optional<size_t> bytes = unacknowledged_bytes(accepted.native_handle());
  ASSERT_TRUE(bytes);
  EXPECT_EQ(*bytes, 0u);
}

}  // namespace
}  // namespace dtracer
