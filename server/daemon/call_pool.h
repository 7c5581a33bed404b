// CallPool: the threads that run the daemon's calls, and the per-session queues in front of them.
//
// Why: gRPC's sync server gives every call (and every open stream) one thread of a fixed pool
// until the answer is written. A client that opens idle streams, or never reads its answers,
// holds those threads, and every other client's calls fail "Server Threadpool Exhausted". The
// service now uses gRPC's callback API (the transport holds waiting calls and unread answers
// without a thread) and runs the work of each call here.
//
// Contract
// - submit(key, name, job): runs job(), on the calling thread when fewer than max_inline jobs
//   run that way and its key is free (it then returns after the job), else on a worker thread.
//   Running on the caller saves a cross-thread wake-up per call (measured: 15-19% of a kite
//   flight's wall time through a daemon); the daemon allows one, so that gRPC's few callback
//   threads always have others free for health and short calls while a long Step runs. Jobs
//   queued behind an inline job of their key go to the workers. Jobs with the same non-empty key (a
//   session id) run one at a time, in arrival order: a call waiting for its session holds no
//   thread, so the calls piling up on one session cannot take the threads of the others. Jobs
//   with an empty key (CreateSession, ListSessions, ServerInfo) run as soon as a worker is free.
// - Limits (Options): at most max_workers threads (started when needed, a thread idle for
//   kIdleSeconds ends, down to none); at most max_waiting jobs waiting for a worker in all, and
//   at most max_per_key jobs (running or waiting) per key. submit() refuses a job over a limit:
//   it returns a Refusal saying which limit (the job is not run, and is destroyed before
//   submit() returns); otherwise std::nullopt.
// - saturated(): true while jobs wait for a worker with every worker running a job and the waiting
//   queue more than half full; the callback given to on_saturation() is called on each change
//   (from the thread of the submit() or of the worker that changed it; it must not call back
//   into the pool). The daemon turns it into health NOT_SERVING. Once on_saturation() returns,
//   the callback it replaced is never called again (on_saturation(nullptr) before the things
//   the callback uses are destroyed).
// - A job must not throw (std::terminate otherwise); it runs with no lock of the pool held.
// - When the system refuses a thread (TasksMax, memory), the live workers take the job later;
//   with no worker alive, submit() refuses it ("cannot start a call thread"): never an
//   exception, never the end of the process.
// - The destructor waits for the running jobs and runs the waiting ones (the daemon destroys
//   the pool after gRPC's shutdown, when no new job can come).
// - Thread-safe.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <list>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace vortexd::daemon {

class CallPool {
 public:
  struct Options {
    int max_workers = 16;    ///< >= 1
    int max_waiting = 1024;  ///< >= 1: jobs waiting for a worker, all keys together
    int max_per_key = 64;    ///< >= 1: jobs of one key, running or waiting
    int max_inline = 1;      ///< >= 0: jobs that may run on the submitting thread at once
  };
  /// Why submit() refused a job: the limit and its value, for the client's message.
  struct Refusal {
    std::string message;
  };
  static constexpr int kIdleSeconds = 30;

  explicit CallPool(Options options);
  ~CallPool();
  CallPool(const CallPool&) = delete;
  CallPool& operator=(const CallPool&) = delete;

  /// `name`: what the refusal of the per-key limit calls the key ("session 's-1'").
  std::optional<Refusal> submit(const std::string& key, const std::string& name,
                                std::function<void()> job);

  bool saturated() const;
  void on_saturation(std::function<void(bool saturated)> callback);

  /// For metrics and tests: workers running a job, jobs waiting for a worker, threads alive.
  int busy() const;
  int waiting() const;
  int threads() const;

 private:
  struct Key {
    std::deque<std::function<void()>> jobs;  ///< front() is running or queued for a worker
  };
  struct Ready {
    std::function<void()> job;
    std::string key;  ///< "" = no key
  };
  void worker(std::list<std::thread>::iterator self);
  /// Queues a ready job for a worker; starts a thread when none is idle. Lock held. False (the
  /// job not queued) only when no thread exists and the system refuses to start one.
  bool dispatch(Ready ready, std::unique_lock<std::mutex>& lock);
  /// Runs the jobs of `key` on this thread until none is left (no thread could take them).
  void run_here(const std::string& key, std::unique_lock<std::mutex>& lock);
  /// Re-evaluates saturated_; returns the callback to call (outside the lock) on a change.
  std::function<void()> update_saturation();

  const Options options_;
  mutable std::mutex mutex_;
  std::mutex notify_mutex_;  ///< orders the on_saturation calls
  std::condition_variable work_;
  std::condition_variable idle_;  ///< the destructor waits for the threads on it
  std::deque<Ready> ready_;
  std::unordered_map<std::string, Key> keys_;
  int threads_ = 0;
  int idle_threads_ = 0;
  int busy_ = 0;
  int inline_ = 0;  ///< jobs running on their submitter's thread
  bool stopping_ = false;
  bool saturated_ = false;
  std::function<void(bool)> on_saturation_;
  std::list<std::thread> running_;  ///< the live threads
  std::vector<std::thread>
      finished_;  ///< ended threads, joined when the next starts or by the destructor
};

}  // namespace vortexd::daemon
