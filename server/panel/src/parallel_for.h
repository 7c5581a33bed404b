// parallel_for: the engine's parallel loops, and no OpenMP at all for one thread.
//
// Contract
// - parallel_for(n, threads, schedule, body) calls body(i) once for every i in [0, n). With
//   threads > 1 and n > 1 it runs them on `threads` OpenMP threads with the given schedule
//   (static, or dynamic with Schedule::chunk iterations per task); otherwise on the calling
//   thread, in order, without entering OpenMP.
// - The iterations must be independent (each writes its own outputs): the results are then the
//   same bits for every thread count.
// - Why not `#pragma omp parallel for if (threads > 1)`: a region that the if clause makes serial
//   still enters libgomp, which costs a futex system call on every call from a thread other than
//   the process's first (the daemon's gRPC threads): about 5 us each on this project's 2-core
//   VMs, and a kite step has about twenty regions.
// - Exceptions must not leave body on the OpenMP path (OpenMP terminates the process); the
//   engine's loop bodies do not throw.
#pragma once

namespace vortexd::panel::detail {

struct Schedule {
  bool dynamic = false;
  int chunk = 1;  ///< iterations per task for a dynamic schedule
  static Schedule fixed() { return {}; }
  static Schedule dynamic_chunks(int chunk) { return {true, chunk}; }
};

template <class Body>
void parallel_for(int n, int threads, Schedule schedule, const Body& body) {
  if (threads <= 1 || n <= 1) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  if (schedule.dynamic) {
#pragma omp parallel for schedule(dynamic, schedule.chunk) num_threads(threads)
    for (int i = 0; i < n; ++i) body(i);
  } else {
#pragma omp parallel for schedule(static) num_threads(threads)
    for (int i = 0; i < n; ++i) body(i);
  }
}

}  // namespace vortexd::panel::detail
