#include "obms/control/worker.hpp"

#include <spdlog/spdlog.h>

namespace obms {

Worker::Worker(std::function<void()> wake) : wake_(std::move(wake)), thread_([this] { run(); }) {}

Worker::~Worker() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void Worker::post(std::function<Completion()> job, ReplyTo to) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back(Job{std::move(job), to});
  }
  cv_.notify_one();
}

std::vector<Completion> Worker::take_completions() {
  std::lock_guard lock(mutex_);
  std::vector<Completion> out;
  out.swap(done_);
  return out;
}

void Worker::run() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stopping, and nothing left to run
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    std::optional<Completion> c;
    try {
      c = job.run();
    } catch (const std::exception& e) {
      // A job must answer: one that throws (out of memory, a bug) answers
      // its client with an internal error rather than taking the daemon
      // down or leaving the request without a reply.
      spdlog::error("worker job failed: {}", e.what());
      if (job.to.client_id != 0) {
        c = AnswerReady{job.to, ReplyError{proto::ErrorCode::internal, std::string("the request failed: ") + e.what()}};
      }
    }
    {
      std::lock_guard lock(mutex_);
      if (c) done_.push_back(std::move(*c));
    }
    if (wake_) wake_();
  }
}

}  // namespace obms
