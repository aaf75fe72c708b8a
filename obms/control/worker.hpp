#pragma once
// The worker thread: everything the control thread must not wait for (files,
// fsync, serialisation, SQLite reads, retraining) runs here, one job at a
// time, in the order posted. A job returns a typed Completion; the control
// thread takes completions between ticks (Supervisor::process_requests) and
// finishes the request there: it checks the mode and lease *then*, because
// they may have changed while the job ran, and it answers the client.
//
// Jobs never touch control-thread state: they get copies (a model snapshot,
// a file name) and references to thread-safe objects (the store).

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "common/result.hpp"
#include "learn/model.hpp"
#include "obms/control/replies.hpp"
#include "store/replay.hpp"

namespace obms {

/// Who a completion answers.
struct ReplyTo {
  std::uint64_t client_id = 0;         ///< 0: nobody (an internal job)
  std::optional<std::uint64_t> id;     ///< request id to echo
};

/// The job's answer is final: send it (session_list, retrain without load).
struct AnswerReady {
  ReplyTo to;
  Answer answer;
};
/// model_save finished (the file is written and synced, or not).
struct ModelWritten {
  ReplyTo to;
  std::string name;                    ///< model name, on success the daemon's current one
  Answer answer;                       ///< a ModelSavedResult or the error
};
/// A model file was read and parsed (model_load, retrain with load).
struct ModelRead {
  ReplyTo to;
  std::string name;
  std::string path;
  common::Result<learn::Model> model;
  std::optional<RetrainResult> retrain;  ///< retrain's result, for "retrain ... load"
};
/// session_start: the learner was serialised and the session queued.
struct SessionOpened {
  ReplyTo to;
  common::Result<std::int64_t> session;
  std::optional<std::int64_t> ended;   ///< the session this one ended
};
/// replay: the session is open for playback, or why not.
struct ReplayOpened {
  ReplyTo to;
  std::variant<ReplyError, std::shared_ptr<store::Replayer>> replayer;
};

using Completion = std::variant<AnswerReady, ModelWritten, ModelRead, SessionOpened, ReplayOpened>;

class Worker {
 public:
  /// `wake` is called (from the worker) after each completion, to wake the
  /// control thread; it must not block.
  explicit Worker(std::function<void()> wake);
  /// Runs what is queued, then joins.
  ~Worker();
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  /// Queues a job (any thread). `to` is whom it answers: a job that throws
  /// (out of memory, a bug) answers them with an `internal` error, so no
  /// acknowledged request is left without its reply.
  void post(std::function<Completion()> job, ReplyTo to = {});
  /// Takes the finished jobs' completions (control thread).
  [[nodiscard]] std::vector<Completion> take_completions();

 private:
  void run();

  std::function<void()> wake_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  struct Job {
    std::function<Completion()> run;
    ReplyTo to;
  };
  std::deque<Job> jobs_;
  std::vector<Completion> done_;
  bool stop_ = false;
  std::thread thread_;  // last: started once the rest exists
};

}  // namespace obms
