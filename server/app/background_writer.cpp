#include "server/app/background_writer.h"

#include <sys/resource.h>
#include <unistd.h>

namespace dtracer {

BackgroundWriter::BackgroundWriter(WriterOptions options)
    : options_(options), worker_([this] { work(); }) {}

BackgroundWriter::~BackgroundWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  worker_.join();
}

void BackgroundWriter::post(std::function<void()> job, std::string done) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (options_.max_pending > 0)
      idle_.wait(lock, [this] { return pending() < options_.max_pending; });
    jobs_.emplace_back(std::move(job), std::move(done));
  }
  wake_.notify_all();
}

std::vector<WriteResult> BackgroundWriter::take_results() {
  std::vector<WriteResult> taken;
  std::lock_guard<std::mutex> lock(mutex_);
  taken.swap(results_);
  return taken;
}

void BackgroundWriter::wait_idle() {
  std::unique_lock<std::mutex> lock(mutex_);
  idle_.wait(lock, [this] { return pending() == 0; });
}

void BackgroundWriter::work() {
  // A failed setpriority leaves the worker at the process's priority: slower
  // for the rest, never wrong.
  if (options_.nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options_.nice);
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
    if (jobs_.empty()) return;  // stopping, and nothing left to write
    auto [job, done] = std::move(jobs_.front());
    jobs_.pop_front();
    running_job_ = true;
    lock.unlock();
    WriteResult result{std::move(done), false};
    try {
      job();
    } catch (const std::exception& error) {
      result = {error.what(), true};
    } catch (...) {
      result = {"a write failed (an exception of no standard type)", true};
    }
    lock.lock();
    running_job_ = false;
    results_.push_back(std::move(result));
    idle_.notify_all();
  }
}

}  // namespace dtracer
