// Writes files on a worker thread of its own, so that neither the display's
// UI thread nor a sequence's clients wait for the encoding (a 640x480 BMP
// takes about 3 ms, a PNG or EXR more). Jobs run one at a time in the order
// posted; their outcomes come back as messages for the panel or the log.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace dtracer {

struct WriteResult {
  std::string message;  // the job's `done` text, or the error
  bool error = false;
};

struct WriterOptions {
  // post() waits while this many jobs are queued or running (0: never), so
  // that frames waiting to be written cannot pile up in memory.
  size_t max_pending = 0;
  // The worker's nice value (0: the process's own).
  int nice = 0;
};

class BackgroundWriter {
 public:
  explicit BackgroundWriter(WriterOptions options = {});
  ~BackgroundWriter();  // finishes every job posted before it
  BackgroundWriter(const BackgroundWriter&) = delete;
  BackgroundWriter& operator=(const BackgroundWriter&) = delete;

  // `job` runs on the worker; `done` is its message when it returns, an
  // exception's what() when it throws.
  void post(std::function<void()> job, std::string done);
  // Outcomes since the last call, oldest first.
  std::vector<WriteResult> take_results();
  void wait_idle();  // until every job posted so far has run

 private:
  void work();
  size_t pending() const { return jobs_.size() + (running_job_ ? 1 : 0); }

  const WriterOptions options_;
  std::mutex mutex_;
  std::condition_variable wake_;  // the worker: a job or stopping
  std::condition_variable idle_;  // post() and wait_idle(): a job finished
  std::deque<std::pair<std::function<void()>, std::string>> jobs_;
  std::vector<WriteResult> results_;
  bool running_job_ = false;
  bool stopping_ = false;
  std::thread worker_;  // last: starts after the state above exists
};

}  // namespace dtracer
