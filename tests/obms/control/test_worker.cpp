// Worker on its own (issue 26): the control thread hands it what it must not
// wait for, and takes the answers back between ticks (obms/control/worker.hpp).
// The rules: jobs run on the worker's thread, one at a time, in the order
// posted; every finished job's completion is ready when the worker wakes the
// control thread; a job that throws answers nobody and the worker goes on;
// destroying the worker runs what is still queued.
//
// Nothing here waits for a time to pass: the tests wait on the wake-up the
// worker gives (with a generous upper bound, only so that a broken worker
// fails instead of hanging) and hold a job back with a gate the test opens.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "obms/control/worker.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;

// An upper bound for a wake-up that must come, never a timing claim.
constexpr auto kMustComeWithin = 20s;

// The control thread's side: counts the worker's wake-ups.
class Waker {
 public:
  void wake() {
    {
      std::lock_guard lock(mutex_);
      ++wakes_;
    }
    cv_.notify_all();
  }
  /// True once the worker woke the control thread `n` times.
  bool wait_for(int n) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, kMustComeWithin, [&] { return wakes_ >= n; });
  }
  int wakes() {
    std::lock_guard lock(mutex_);
    return wakes_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  int wakes_ = 0;
};

// Holds a job back until the test opens it (or the test ends, so that a
// failed assertion never leaves the worker's destructor waiting for it).
class Gate {
 public:
  ~Gate() { open(); }
  void open() { std::call_once(opened_, [this] { promise_.set_value(); }); }
  void wait() const { future_.wait(); }

 private:
  std::promise<void> promise_;
  std::shared_future<void> future_ = promise_.get_future().share();
  std::once_flag opened_;
};

Completion answer(std::uint64_t client) { return AnswerReady{ReplyTo{client, std::nullopt}, NoiseResult{}}; }

std::vector<std::uint64_t> clients(const std::vector<Completion>& done) {
  std::vector<std::uint64_t> out;
  for (const auto& c : done) out.push_back(std::get<AnswerReady>(c).to.client_id);
  return out;
}

TEST(Worker, RunsJobsOffThePostingThread) {
  Waker waker;
  Worker worker([&] { waker.wake(); });
  std::thread::id ran_on;  // written by the job, read after its completion was taken
  worker.post([&] {
    ran_on = std::this_thread::get_id();
    return answer(1);
  });
  ASSERT_TRUE(waker.wait_for(1));
  ASSERT_EQ(worker.take_completions().size(), 1u);
  EXPECT_NE(ran_on, std::thread::id());
  EXPECT_NE(ran_on, std::this_thread::get_id());
}

TEST(Worker, PostReturnsWhileTheJobIsStillRunning) {
  Waker waker;
  Worker worker([&] { waker.wake(); });
  Gate gate;
  worker.post([&] {
    gate.wait();
    return answer(1);
  });
  // The control thread got here with the job held back: it did not wait.
  EXPECT_TRUE(worker.take_completions().empty());
  EXPECT_EQ(waker.wakes(), 0);
  gate.open();
  ASSERT_TRUE(waker.wait_for(1));
  EXPECT_EQ(clients(worker.take_completions()), std::vector<std::uint64_t>{1});
}

TEST(Worker, DeliversCompletionsInTheOrderTheJobsWerePosted) {
  Waker waker;
  Worker worker([&] { waker.wake(); });
  Gate gate;
  // The first job holds the rest in the queue, so the worker has several to
  // choose from when it goes on.
  worker.post([&] {
    gate.wait();
    return answer(0);
  });
  constexpr int kJobs = 8;
  for (int i = 1; i <= kJobs; ++i) {
    worker.post([i] { return answer(static_cast<std::uint64_t>(i)); });
  }
  gate.open();
  ASSERT_TRUE(waker.wait_for(kJobs + 1));
  EXPECT_EQ(clients(worker.take_completions()), (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  // Taken means gone: the next call gets only what finished since.
  EXPECT_TRUE(worker.take_completions().empty());
}

TEST(Worker, RunsOneJobAtATime) {
  Waker waker;
  Worker worker([&] { waker.wake(); });
  Gate gate;
  std::atomic<int> running{0};
  std::atomic<int> most_at_once{0};
  auto job = [&](std::uint64_t n, bool held) {
    return [&, n, held] {
      const int now = ++running;
      int seen = most_at_once.load();
      while (now > seen && !most_at_once.compare_exchange_weak(seen, now)) {
      }
      if (held) gate.wait();
      --running;
      return answer(n);
    };
  };
  worker.post(job(0, true));  // while it is held, nothing else may start
  for (std::uint64_t n = 1; n <= 4; ++n) worker.post(job(n, false));
  gate.open();
  ASSERT_TRUE(waker.wait_for(5));
  EXPECT_EQ(worker.take_completions().size(), 5u);
  EXPECT_EQ(most_at_once.load(), 1);
}

TEST(Worker, EachCompletionIsReadyWhenItsWakeUpComes) {
  // The control thread takes completions when it is woken: a wake-up before
  // the completion is stored would leave it waiting for the next tick.
  std::mutex mutex;
  std::vector<std::size_t> ready_at_wake;
  Waker waker;
  Worker* self = nullptr;
  Worker worker([&] {
    const std::size_t ready = self->take_completions().size();
    {
      std::lock_guard lock(mutex);
      ready_at_wake.push_back(ready);
    }
    waker.wake();
  });
  self = &worker;  // before the first post, which orders it before any wake-up
  for (std::uint64_t n = 1; n <= 3; ++n) worker.post([n] { return answer(n); });
  ASSERT_TRUE(waker.wait_for(3));
  std::lock_guard lock(mutex);
  EXPECT_EQ(ready_at_wake, (std::vector<std::size_t>{1, 1, 1}));
}

TEST(Worker, AJobThatThrowsAnswersItsClientWithAnInternalErrorAndTheNextStillRuns) {
  Waker waker;
  Worker worker([&] { waker.wake(); });
  worker.post([]() -> Completion { throw std::runtime_error("disk gone"); }, ReplyTo{1, 41});
  worker.post([]() -> Completion { throw std::runtime_error("internal job"); });  // answers nobody
  worker.post([] { return answer(2); });
  ASSERT_TRUE(waker.wait_for(3));
  const auto done = worker.take_completions();
  // The request is answered, not left pending for ever (its client would
  // wait behind it); the internal job, which has no client, is not.
  EXPECT_EQ(clients(done), (std::vector<std::uint64_t>{1, 2}));
  const auto& failed = std::get<AnswerReady>(done.front());
  EXPECT_EQ(failed.to.id, 41u);
  const auto* e = std::get_if<ReplyError>(&failed.answer);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->code, proto::ErrorCode::internal);
  EXPECT_NE(e->message.find("disk gone"), std::string::npos) << e->message;
}

TEST(Worker, DestructionRunsWhatIsStillQueued) {
  Waker waker;
  std::atomic<int> ran{0};
  {
    Gate gate;
    auto worker = std::make_unique<Worker>([&] { waker.wake(); });
    worker->post([&] {
      gate.wait();
      ++ran;
      return answer(0);
    });
    for (std::uint64_t n = 1; n <= 4; ++n) {
      worker->post([&, n] {
        ++ran;
        return answer(n);
      });
    }
    // Opened just before the destructor: most of the queue is still waiting
    // when it asks the worker to stop, and a shutdown that dropped it fails here.
    gate.open();
    worker.reset();
  }
  EXPECT_EQ(ran.load(), 5);
  EXPECT_EQ(waker.wakes(), 5);
}

}  // namespace
}  // namespace obms
