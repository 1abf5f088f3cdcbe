// Writes files off the UI thread: encoding a PNG or EXR takes longer than a
// UI frame, and an animation rendered to files writes one per frame. Jobs
// run in order on one worker thread; their outcomes come back as messages
// for the panel and the log.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace dtracer {

struct WriteResult {
  std::string message;  // "wrote FILE" or the error
  bool error = false;
};

class BackgroundWriter {
 public:
  BackgroundWriter();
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

  std::mutex mutex_;
  std::condition_variable wake_;  // the worker: a job or stopping
  std::condition_variable idle_;  // wait_idle(): a job finished
  std::deque<std::pair<std::function<void()>, std::string>> jobs_;
  std::vector<WriteResult> results_;
  bool running_job_ = false;
  bool stopping_ = false;
  std::thread worker_;  // last: starts after the state above exists
};

}  // namespace dtracer
