// CallPool (server/daemon/call_pool.h): per-key order, the limits and their messages,
// saturation, and the destructor running what waits.
#include "call_pool.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace {

using vortexd::daemon::CallPool;

/// A latch the jobs wait on until the test opens it.
class Gate {
 public:
  void wait() {
    std::unique_lock lock(mutex_);
    ++waiting_;
    changed_.notify_all();
    changed_.wait(lock, [this] { return open_; });
  }
  void open() {
    const std::lock_guard lock(mutex_);
    open_ = true;
    changed_.notify_all();
  }
  /// Waits until `n` jobs are inside wait().
  bool reached(int n) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(20), [&] { return waiting_ >= n; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  int waiting_ = 0;
  bool open_ = false;
};

TEST(CallPool, JobsOfOneKeyRunOneAtATimeInOrder) {
  std::vector<int> order;
  std::mutex m;
  std::atomic<int> inside{0}, most{0};
  {
    CallPool pool({8, 100, 100, 0});
    for (int i = 0; i < 50; ++i) {
      ASSERT_FALSE(pool.submit("s-1", "session 's-1'", [&, i] {
        const int now = ++inside;
        most = std::max(most.load(), now);
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        {
          const std::lock_guard lock(m);
          order.push_back(i);
        }
        --inside;
      }));
    }
  }  // the destructor runs what waits
  ASSERT_EQ(order.size(), 50U);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(order[i], i);
  EXPECT_EQ(most.load(), 1) << "two jobs of one key ran at once";
}

TEST(CallPool, DifferentKeysRunInParallelAndAWaitingKeyHoldsNoThread) {
  Gate gate;
  CallPool pool({2, 4, 16, 0});
  // Ten jobs of one key wait behind its first: they hold no thread, so a second key still runs.
  for (int i = 0; i < 10; ++i) ASSERT_FALSE(pool.submit("a", "session 'a'", [&] { gate.wait(); }));
  ASSERT_TRUE(gate.reached(1));
  std::atomic<bool> ran{false};
  ASSERT_FALSE(pool.submit("b", "session 'b'", [&] { ran = true; }));
  for (int i = 0; i < 2000 && !ran; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_TRUE(ran.load());
  EXPECT_LE(pool.threads(), 2);
  gate.open();
}

TEST(CallPool, LimitsRefuseWithTheirMessage) {
  Gate gate;
  std::vector<bool> saturations;
  std::mutex m;
  {
    CallPool pool({2, 2, 3, 0});
    pool.on_saturation([&](bool s) {
      const std::lock_guard lock(m);
      saturations.push_back(s);
    });
    // Per key: three in flight, the fourth refused, naming what the caller called it.
    for (int i = 0; i < 3; ++i) ASSERT_FALSE(pool.submit("k", "session 'k'", [&] { gate.wait(); }));
    const auto per_key = pool.submit("k", "session 'k'", [] {});
    ASSERT_TRUE(per_key);
    EXPECT_NE(per_key->message.find("session 'k' already has 3 calls in flight"), std::string::npos)
        << per_key->message;
    // Workers: 'k' holds one, 'x' takes the other; two may wait, the next is refused.
    ASSERT_FALSE(pool.submit("", "", [&] { gate.wait(); }));
    ASSERT_TRUE(gate.reached(2));
    EXPECT_FALSE(pool.saturated());
    ASSERT_FALSE(pool.submit("", "", [] {}));
    ASSERT_FALSE(pool.submit("y", "session 'y'", [] {}));
    EXPECT_TRUE(pool.saturated());
    EXPECT_EQ(pool.waiting(), 2);
    const auto busy = pool.submit("", "", [] {});
    ASSERT_TRUE(busy);
    EXPECT_NE(busy->message.find("the daemon is busy: its 2 call threads (--threads) are all taken "
                                 "and 2 calls are waiting"),
              std::string::npos)
        << busy->message;
    gate.open();
  }
  ASSERT_GE(saturations.size(), 2U);
  EXPECT_TRUE(saturations.front());
  EXPECT_FALSE(saturations.back());
}

// The system refuses threads: run as 'nobody' with RLIMIT_NPROC 1 in a child process (root is
// exempt from the limit, and only root may switch users). The pool refuses the job it cannot
// start a thread for, with its message, and the process goes on.
TEST(CallPool, AThreadTheSystemRefusesIsARefusalNotTheEndOfTheProcess) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root (to become nobody with a process limit)";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const rlimit one{1, 1};
    if (setgid(65534) != 0 || setuid(65534) != 0 || setrlimit(RLIMIT_NPROC, &one) != 0)
      std::_Exit(3);
    int code = 0;
    {
      CallPool pool({4, 4, 4, 0});
      bool ran = false;
      const auto refused = pool.submit("k", "session 'k'", [&] { ran = true; });
      if (!refused || refused->message.find("cannot start a call thread") == std::string::npos)
        code = 1;
      if (ran) code = 2;
      bool inline_ran = false;  // a job on the caller's thread needs no new thread
      CallPool here({4, 4, 4, 1});
      if (here.submit("k", "session 'k'", [&] { inline_ran = true; }) || !inline_ran) code = 4;
    }
    std::_Exit(code);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "the child died (signal " << WTERMSIG(status) << ")";
  EXPECT_EQ(WEXITSTATUS(status), 0)
      << "1: no refusal or the wrong message; 2: the job ran; 3: setup; 4: inline";
}

TEST(CallPool, RefusesInvalidLimits) {
  EXPECT_THROW(CallPool({0, 1, 1}), std::invalid_argument);
  EXPECT_THROW(CallPool({1, 0, 1}), std::invalid_argument);
  EXPECT_THROW(CallPool({1, 1, 0}), std::invalid_argument);
  EXPECT_THROW(CallPool({1, 1, 1, -1}), std::invalid_argument);
}

TEST(CallPool, OneJobRunsOnTheCallerAndWhatQueuesBehindItGoesToTheWorkers) {
  const auto caller = std::this_thread::get_id();
  std::thread::id first, second, other;
  Gate gate;
  std::atomic<bool> second_done{false}, other_done{false};
  {
    CallPool pool({2, 4, 16, 1});
    // The first job of key 'a' runs here. While it runs, another thread submits a second job
    // of 'a' (it queues behind) and a job of 'b' (the inline slot is taken: a worker runs it).
    std::thread helper([&] {
      ASSERT_TRUE(gate.reached(1));
      ASSERT_FALSE(pool.submit("a", "session 'a'", [&] {
        second = std::this_thread::get_id();
        second_done = true;
      }));
      ASSERT_FALSE(pool.submit("b", "session 'b'", [&] {
        other = std::this_thread::get_id();
        other_done = true;
      }));
      for (int i = 0; i < 2000 && !other_done; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      EXPECT_FALSE(second_done.load()) << "a job of 'a' ran beside the running one";
      gate.open();
    });
    ASSERT_FALSE(pool.submit("a", "session 'a'", [&] {
      first = std::this_thread::get_id();
      gate.wait();
    }));
    helper.join();
  }
  EXPECT_EQ(first, caller);
  EXPECT_TRUE(second_done.load());
  EXPECT_NE(second, caller);
  EXPECT_NE(other, caller);
  EXPECT_NE(other, std::thread::id());
}

}  // namespace
