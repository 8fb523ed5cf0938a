// Data-parallel loops on OpenMP's threads: the same threads LibTorch's operators run on (Debian's
// LibTorch uses GCC's OpenMP), so that lhmap's own per-point work between two network calls uses
// the cores that LibTorch's threads would otherwise spin on (docs/development.md, "Threads").
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace lhmap {

/// The threads ForEachBlock runs on from the calling thread: omp_get_max_threads (1 without
/// OpenMP).
int ParallelThreads();
/// Sets that number for the calling thread (omp_set_num_threads; no effect without OpenMP). It is
/// the same setting LibTorch's CPU operators follow, so lhmap's network runtime
/// (nn/runtime.h, num_threads) sets both.
void SetParallelThreads(int threads);

/// The number of blocks ForEachBlock cuts [0, n) into: ceil(n / block_size) (0 for n <= 0).
int64_t NumBlocks(int64_t n, int64_t block_size);

/// Calls fn(block, begin, end) once for each block of [0, n): block b covers
/// [b * block_size, min(n, (b + 1) * block_size)). The blocks run on OpenMP's threads (as many as
/// omp_get_max_threads of the calling thread: OMP_NUM_THREADS, or what LibTorch's num_threads
/// set) when lhmap is built with OpenMP and there are at least two blocks, else one after another
/// on the calling thread; inside another parallel region they run on the calling thread. Which
/// thread runs a block is not fixed, so a caller that collects results per block and joins them in
/// block order gets the same result on any number of threads. If fn throws, the blocks not yet
/// started are skipped and the first exception caught is rethrown here once the others are done.
void ForEachBlock(int64_t n, int64_t block_size,
                  const std::function<void(int64_t block, int64_t begin, int64_t end)>& fn);

/// ForEachBlock whose blocks each collect items in a vector of their own: fn(begin, end, items)
/// for each block; then every block's items are appended to `out` in block order, the same on
/// any number of threads. `scratch` (optional) keeps the per-block vectors between calls.
template <typename T, typename Fn>
void AppendInBlockOrder(int64_t n, int64_t block_size, Fn&& fn, std::vector<T>* out,
                        std::vector<std::vector<T>>* scratch = nullptr) {
  std::vector<std::vector<T>> local;
  std::vector<std::vector<T>>& blocks = scratch != nullptr ? *scratch : local;
  blocks.resize(static_cast<size_t>(NumBlocks(n, block_size)));
  for (std::vector<T>& items : blocks) items.clear();
  ForEachBlock(n, block_size, [&](int64_t block, int64_t begin, int64_t end) {
    fn(begin, end, blocks[static_cast<size_t>(block)]);
  });
  for (const std::vector<T>& items : blocks) out->insert(out->end(), items.begin(), items.end());
}

}  // namespace lhmap
