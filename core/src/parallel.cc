#include "lhmap/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace lhmap {

int ParallelThreads() {
#if defined(_OPENMP)
  return omp_get_max_threads();
#else
  return 1;
#endif
}

void SetParallelThreads(int threads) {
  if (threads < 1) {
    throw std::invalid_argument("SetParallelThreads: threads must be at least 1, got " +
                                std::to_string(threads));
  }
#if defined(_OPENMP)
  omp_set_num_threads(threads);
#endif
}

int64_t NumBlocks(int64_t n, int64_t block_size) {
  if (block_size <= 0) throw std::invalid_argument("ForEachBlock: block_size must be positive");
  return n <= 0 ? 0 : (n + block_size - 1) / block_size;
}

void ForEachBlock(int64_t n, int64_t block_size,
                  const std::function<void(int64_t block, int64_t begin, int64_t end)>& fn) {
  const int64_t blocks = NumBlocks(n, block_size);
  // An exception must not leave an OpenMP region: the first is kept and the blocks not yet
  // started are skipped.
  std::exception_ptr error;
  std::once_flag error_once;
  std::atomic<bool> failed{false};
  auto run = [&](int64_t b) {
    if (failed.load(std::memory_order_relaxed)) return;
    try {
      fn(b, b * block_size, std::min(n, (b + 1) * block_size));
    } catch (...) {
      std::call_once(error_once, [&] { error = std::current_exception(); });
      failed.store(true, std::memory_order_relaxed);
    }
  };
#if defined(_OPENMP)
#pragma omp parallel for schedule(dynamic, 1) if (blocks > 1)
  for (int64_t b = 0; b < blocks; ++b) run(b);
#else
  for (int64_t b = 0; b < blocks; ++b) run(b);
#endif
  if (error) std::rethrow_exception(error);
}

}  // namespace lhmap
