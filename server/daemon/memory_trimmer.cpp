#include "memory_trimmer.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace vortexd::daemon {

MemoryTrimmer::MemoryTrimmer(std::chrono::milliseconds period, std::size_t threshold_bytes) {
  thread_ = std::thread([this, period, threshold_bytes] {
    std::unique_lock lock(mutex_);
    while (!wake_.wait_for(lock, period, [this] { return stop_; })) {
      lock.unlock();
      const bool trim = free_held_bytes() > threshold_bytes;
#if defined(__GLIBC__)
      if (trim) malloc_trim(0);
#endif
      lock.lock();
      if (trim) ++trims_;
    }
  });
}

MemoryTrimmer::~MemoryTrimmer() {
  {
    const std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

std::size_t MemoryTrimmer::free_held_bytes() {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || __GLIBC_MINOR__ >= 33)
  return mallinfo2().fordblks;
#else
  return 0;
#endif
}

int MemoryTrimmer::trims() const {
  const std::lock_guard lock(mutex_);
  return trims_;
}

}  // namespace vortexd::daemon
