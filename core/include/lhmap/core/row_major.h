// Row-major order of things on an image's pixels, whatever order they come in (the projection's
// occupied pixels, the edge alignment's projected points: docs/maps.md, "LHMap files").
#pragma once

#include <vector>

namespace lhmap {

/// Sorts `items` into the row-major order of their pixels in a width x height image: a counting
/// sort by column (`column(item)`, in [0, width)), then a stable one by row (`row(item)`, in
/// [0, height)), linear in the items and the image's sides. Items on one pixel keep their order.
/// `scratch` and `counts` are work buffers, kept by the caller between calls.
template <typename T, typename Column, typename Row>
void SortRowMajor(int width, int height, Column column, Row row, std::vector<T>* items,
                  std::vector<T>* scratch, std::vector<int>* counts) {
  scratch->resize(items->size());
  auto counting_sort = [counts](int buckets, auto key, const std::vector<T>& from,
                                std::vector<T>* to) {
    counts->assign(buckets + 1, 0);
    for (const T& item : from) ++(*counts)[key(item) + 1];
    for (int b = 0; b < buckets; ++b) (*counts)[b + 1] += (*counts)[b];
    for (const T& item : from) (*to)[(*counts)[key(item)]++] = item;
  };
  counting_sort(width, column, *items, scratch);
  counting_sort(height, row, *scratch, items);
}

}  // namespace lhmap
