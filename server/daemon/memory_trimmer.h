// MemoryTrimmer: gives back to the system the memory that glibc's malloc keeps after it is freed.
//
// Why: a refused request still costs what gRPC buffered of it. Twenty refused 200 MB requests
// left the daemon at 211 MB resident (from 17 MB), and it stayed there: glibc keeps freed
// memory in its arenas (issue 12). malloc_trim(0) gives it back (measured: 246 -> 18 MB).
//
// Contract
// - A thread checks every `period` how much memory the arenas hold free (mallinfo2: fordblks)
//   and calls malloc_trim(0) when it is above `threshold_bytes`. The check costs microseconds;
//   a trim, milliseconds, and it touches only free memory (never a live allocation).
// - trims(): how many trims ran (for tests and logs). The destructor stops the thread (within
//   one wake-up: it is woken, not waited out).
// - Thread-safe. Without glibc (no mallinfo2) it does nothing.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <thread>

namespace vortexd::daemon {

class MemoryTrimmer {
 public:
  MemoryTrimmer(std::chrono::milliseconds period, std::size_t threshold_bytes);
  ~MemoryTrimmer();
  MemoryTrimmer(const MemoryTrimmer&) = delete;
  MemoryTrimmer& operator=(const MemoryTrimmer&) = delete;

  /// Bytes the arenas hold free now (0 without glibc).
  static std::size_t free_held_bytes();
  int trims() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  int trims_ = 0;
  std::thread thread_;
};

}  // namespace vortexd::daemon
