// A minimal parallel loop over an index range on all cores.
#ifndef SUSPCAL_INTERNAL_PARALLEL_H_
#define SUSPCAL_INTERNAL_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace suspcal::internal {

// Calls body(k) for k = 0 .. n-1, spread over the hardware threads. The first exception
// thrown by a body stops the loop (no further k is started) and is rethrown here after
// all threads have stopped.
template <typename Body>
void ParallelFor(int n, const Body& body) {
  const int workers = std::max(
      1, std::min<int>(n, static_cast<int>(std::thread::hardware_concurrency())));
  std::atomic<int> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    for (int k = next++; k < n; k = next++) {
      try {
        body(k);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = n;
      }
    }
  };
  std::vector<std::thread> threads;
  for (int w = 1; w < workers; ++w) threads.emplace_back(work);
  work();
  for (auto& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace suspcal::internal

#endif  // SUSPCAL_INTERNAL_PARALLEL_H_
