// A minimal parallel for-loop over independent work items (scans, submaps).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace ogm2pgbm {

// Runs f(i) for every i in [0, n) on `threads` threads (0 = all cores). Items are handed out one at a time,
// so results are identical for any thread count as long as f(i) only writes item i's output.
template <class F>
void parallelFor(size_t n, int threads, F f) {
  const int t = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (t <= 1 || n < 2) {
    for (size_t i = 0; i < n; ++i) f(i);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int k = 0; k < std::min<int>(t, static_cast<int>(n)); ++k)
    pool.emplace_back([&] {
      for (size_t i = next++; i < n; i = next++) f(i);
    });
  for (auto& th : pool) th.join();
}

}  // namespace ogm2pgbm
