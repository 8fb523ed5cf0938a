// CMRNet's occlusion filter of DepthProjector (docs/maps.md, "Occlusion filter"): its buffers,
// and the visibility test, four lanes at a time.
#include <algorithm>
#include <cmath>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#elif defined(__aarch64__)
#include <arm_neon.h>
#endif
#include <limits>

#include "lhmap/core/parallel.h"
#include "lhmap/core/projection.h"

namespace lhmap {
namespace {

// Four floats, and four lane masks (all bits set = true), as GCC and Clang vector extensions: SSE2
// on x86-64, NEON on ARM, plain code elsewhere.
constexpr int kLanes = 4;
using Floats = float __attribute__((vector_size(16)));
using Mask = int32_t __attribute__((vector_size(16)));

Floats Load(const float* p) {
  Floats v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
Floats Splat(float x) { return Floats{x, x, x, x}; }
// The lanes of a where m is set, else 0.
Floats Keep(Mask m, Floats a) { return reinterpret_cast<Floats>(m & reinterpret_cast<Mask>(a)); }
// The lanes of a where m is set, else those of b.
Floats Select(Mask m, Floats a, Floats b) {
  return reinterpret_cast<Floats>((m & reinterpret_cast<Mask>(a)) |
                                  (~m & reinterpret_cast<Mask>(b)));
}
// Lane-wise maximum of numbers (no NaN).
Floats Max(Floats a, Floats b) {
#if defined(__SSE2__)
  return _mm_max_ps(a, b);
#elif defined(__aarch64__)
  return vmaxq_f32(a, b);
#else
  return Select(a > b, a, b);
#endif
}
// Lane-wise minimum of numbers (no NaN).
Floats Min(Floats a, Floats b) {
#if defined(__SSE2__)
  return _mm_min_ps(a, b);
#elif defined(__aarch64__)
  return vminq_f32(a, b);
#else
  return Select(a < b, a, b);
#endif
}
float HorizontalMax(Floats v) { return std::max(std::max(v[0], v[1]), std::max(v[2], v[3])); }
// Bit i set where lane i of m is.
int LaneBits(Mask m) {
#if defined(__SSE2__)
  return _mm_movemask_ps(reinterpret_cast<Floats>(m));
#else
  return (m[0] != 0) | (m[1] != 0) << 1 | (m[2] != 0) << 2 | (m[3] != 0) << 3;
#endif
}
// The lane mask of the low 4 bits of `bits`.
Mask LanesOf(uint64_t bits) {
  const int32_t b = static_cast<int32_t>(bits & 0xF);
  return (Mask{1, 2, 4, 8} & Mask{b, b, b, b}) != Mask{0, 0, 0, 0};
}
// The n low bits (n in [0, 64]).
uint64_t LowBits(int n) { return n >= 64 ? ~0ull : (1ull << n) - 1; }
constexpr int kMaxRadius = 50;  // ProjectionOptions::Check's bound
// The visibility test's pixels per block of work (ForEachBlock).
constexpr int64_t kPixelsPerBlock = 512;

// The dot of a neighbour c whose ray is within theta (radians) of v's and whose range is at most
// kappa |v| (kappa < cos theta) is at least (1 - kappa cos theta) / |(1 - kappa cos theta,
// kappa sin theta)|: the angle at v of the triangle camera, v, c grows with c's range and with
// the angle between the rays. The largest kappa (less a margin) whose bound is at least `level`,
// 0 if there is none.
double NearerFactorForDot(double theta, double level) {
  if (!(theta < M_PI / 2) || level > 1.0) return 0.0;
  auto bound = [&](double kappa) {
    const double a = 1.0 - kappa * std::cos(theta), b = kappa * std::sin(theta);
    return a / std::hypot(a, b);
  };
  double lo = 0.0, hi = std::cos(theta);  // bound(lo) >= level
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (bound(mid) >= level ? lo : hi) = mid;
  }
  return lo * (1.0 - 1e-6);
}

}  // namespace

void DepthProjector::SetUpOcclusionFilter() {
  const PinholeCamera& camera = image_.camera;
  records_.assign(4 * (static_cast<size_t>(camera.width) * camera.height + 2 * kLanes), 0.0f);
  words_per_row_ = (camera.width + 63) / 64;
  bits_.assign(static_cast<size_t>(words_per_row_) * camera.height + 1, 0);
  ranges_.assign(static_cast<size_t>(camera.width) * camera.height +
                     2 * (options_.occlusion_radius_px + kLanes),
                 std::numeric_limits<float>::infinity());
  // The rays of a window are within theta of v's: both points lie within half a pixel of their
  // pixels' centres, so their image points are at most (r + 1) sqrt(2) pixels apart, and the
  // angle between two rays is at most their normalised image points' distance.
  const double theta =
      (options_.occlusion_radius_px + 1) * std::sqrt(2.0) / std::min(camera.fx, camera.fy);
  // A neighbour can only have a positive dot if it is nearer than |v| / cos(theta).
  nearer_factor_ = theta < M_PI / 2 ? static_cast<float>(1.0 / std::cos(theta)) * (1.0f + 1e-6f)
                                    : std::numeric_limits<float>::infinity();
  // Lower bounds of a quadrant's maximum from its nearest neighbour's range: one nearer than
  // level_factors_[i] |v| has a dot of at least levels_[i] (+1e-5, for rounding), for levels
  // from 0.5 up; threshold / 4 is one of them, so that a point with such a neighbour in every
  // quadrant is hidden.
  const float threshold = static_cast<float>(options_.occlusion_threshold);
  std::vector<float> levels = {0.5f, 0.65f, threshold / 4.0f, 0.85f, 0.95f, 0.99f};
  std::sort(levels.begin(), levels.end());
  for (const float level : levels) {
    const double factor = NearerFactorForDot(theta, level + 1e-5);
    if (factor > 0.0 && level > 0.0f && (levels_.empty() || level > levels_.back())) {
      levels_.push_back(level);
      level_factors_.push_back(static_cast<float>(factor));
    }
  }
}

void DepthProjector::ClearOcclusionBuffers() {
  const int w = image_.camera.width;
  for (const cv::Point& p : touched_) {
    const int id = p.y * w + p.x;
    ranges_[options_.occlusion_radius_px + kLanes + id] = std::numeric_limits<float>::infinity();
    bits_[p.y * words_per_row_ + p.x / 64] = 0;
  }
}

void DepthProjector::OcclusionFilter(const std::vector<Eigen::Vector3f>& points) {
  // CMRNet's visibility test: for point v, in each of the four (r+1)x(r+1) quadrant windows take
  // the largest dot((c - v) / |c - v|, -v / |v|) over neighbours c; v is hidden when the four
  // maxima sum to at least the threshold (neighbours in every direction lie towards the camera).
  //
  // Shortcuts. An empty quadrant contributes -1 (CMRNet's initial value). Within the window all
  // rays are within theta = (r + 1) sqrt(2) / f of v's, so a neighbour can only have a positive
  // dot if |c| < |v| / cos(theta), and one with |c| < kappa |v| has a dot of at least a level
  // that grows as kappa falls (NearerFactorForDot). With a threshold >= 3 (each maximum is
  // <= 1, so every quadrant needs a positive one): every point is first tested for an empty
  // quadrant (ORs of r + 1 bitmap rows, one word test per quadrant); then each quadrant's
  // nearest range, four ranges at a time, proves v visible (a quadrant without a nearer
  // neighbour) or gives lower bounds of the four maxima, which may prove it hidden; otherwise the
  // quadrants are searched smallest bound first, only their nearer pixels and four at a time,
  // and a search stops once the bounds decide. With a lower threshold a quadrant's scan stops
  // once its maximum is within 1e-6 of 1, and the last quadrant's once the sum reaches the
  // threshold (docs/maps.md, "Projection").
  const int w = image_.camera.width, h = image_.camera.height, r = options_.occlusion_radius_px;
  const float threshold = static_cast<float>(options_.occlusion_threshold);
  const auto* index = image_.index.ptr<int32_t>();
  // Visit the pixels row by row (Project sorted them row-major): the windows of consecutive
  // points then share cached rows of the per-pixel records.
  float* records = records_.data() + 4 * kLanes;
  auto point_at = [&](int c) { return Eigen::Map<const Eigen::Vector3f>(records + 4 * c); };
  float* ranges = ranges_.data() + r + kLanes;
  auto range_at = [&](int c) { return ranges[c]; };
  for (const cv::Point& pixel : touched_) {
    const int x = pixel.x, y = pixel.y, id = y * w + x;
    const Eigen::Vector3f& p = points[index[id]];
    float* record = records + 4 * id;
    record[0] = p.x();
    record[1] = p.y();
    record[2] = p.z();
    ranges[id] = p.norm();
    bits_[y * words_per_row_ + x / 64] |= 1ull << (x % 64);
  }
  const float nearer_factor = nearer_factor_;
  const bool bound_decides = threshold >= 3.0f;
  // Within 1e-6 of 1, the largest a dot can be: the most a search is asked to reach (without the
  // bounds, a scan stops there).
  constexpr float kNearlyOne = 1.0f - 1e-6f;
  const uint64_t* bits = bits_.data();
  // Bit j of the result is column x0 + j of a row's bitmap `row` (x1 - x0 < 64; the word after
  // the row's last may be read, its bits are dropped).
  auto columns_of = [](const uint64_t* row, int x0, int x1) {
    const uint64_t* word = row + x0 / 64;
    const int shift = x0 % 64;
    uint64_t out = word[0] >> shift;
    if (shift != 0) out |= word[1] << (64 - shift);
    return out & (x1 - x0 == 63 ? ~0ull : (1ull << (x1 - x0 + 1)) - 1);
  };
  // Calls visit(pixel id) for every occupied pixel of the quadrant window of (x, y) with signs
  // (sx, sy), row by row from (x, y) outwards, while keep_going().
  auto for_each_in_quadrant = [&](int x, int y, int sx, int sy, auto&& keep_going, auto&& visit) {
    const int x0 = sx > 0 ? x : std::max(0, x - r), x1 = sx > 0 ? std::min(w - 1, x + r) : x;
    for (int dy = 0; dy <= r && keep_going(); ++dy) {
      const int yy = y + sy * dy;
      if (yy < 0 || yy >= h) break;
      const uint64_t* row = bits + static_cast<size_t>(yy) * words_per_row_;
      for (uint64_t m = columns_of(row, x0, x1); m != 0 && keep_going(); m &= m - 1) {
        visit(yy * w + x0 + __builtin_ctzll(m));
      }
    }
  };
  // v's position, its direction to the camera, and the range below which a neighbour can have
  // a positive dot, as 4-lane vectors.
  struct Target {
    Eigen::Vector3f v, to_camera;
    Floats vx, vy, vz, ux, uy, uz, nearer4;
  };
  const Floats zero = Splat(0.0f);
  const Mask lane_index = {0, 1, 2, 3};
  // For the 4 pixels from pixel c, of which `lanes` are nearer than t.nearer4: the squared dot
  // (dot^2 / |d|^2) of neighbours with a positive dot, 0 for the others.
  auto squared_dots = [&](const Target& t, ptrdiff_t c, Mask lanes) {
    // Four (x, y, z, unused) records, transposed to one vector per coordinate.
    const float* first = records + 4 * c;
    const Floats r0 = Load(first), r1 = Load(first + 4), r2 = Load(first + 8),
                 r3 = Load(first + 12);
    const Floats xy01 = __builtin_shufflevector(r0, r1, 0, 4, 1, 5);
    const Floats xy23 = __builtin_shufflevector(r2, r3, 0, 4, 1, 5);
    const Floats z01 = __builtin_shufflevector(r0, r1, 2, 6, 2, 6);
    const Floats z23 = __builtin_shufflevector(r2, r3, 2, 6, 2, 6);
    const Floats dx = __builtin_shufflevector(xy01, xy23, 0, 1, 4, 5) - t.vx;
    const Floats dy = __builtin_shufflevector(xy01, xy23, 2, 3, 6, 7) - t.vy;
    const Floats dz = __builtin_shufflevector(z01, z23, 0, 1, 4, 5) - t.vz;
    const Floats dot = dx * t.ux + dy * t.uy + dz * t.uz;
    const Floats n2 = dx * dx + dy * dy + dz * dz;
    const Mask valid = lanes & (dot > zero) & (n2 > zero);
    // (Lanes not valid may divide by 0; their result is dropped.)
    return Keep(valid, dot * dot / n2);
  };
  // The same for the one (nearer) pixel c.
  auto squared_dot = [&](const Target& t, ptrdiff_t c) {
    const Eigen::Vector3f d = point_at(c) - t.v;
    const float dot = d.dot(t.to_camera), n2 = d.squaredNorm();
    return dot > 0.0f && n2 > 0.0f ? dot * dot / n2 : 0.0f;
  };
  // The largest positive dot over a quadrant window of (x, y), or `best` if none is larger; its
  // columns are those of `columns` (bit j: column x0 + j, inside the image), its rows go from y in
  // direction sy. Only neighbours nearer than t.nearer4 can have a positive dot: each window row
  // is first compared with it four ranges at a time, then its nearer pixels are searched four at
  // a time; stops after a row once it reaches `enough`. Squared dots are compared, one root at
  // the end.
  auto quadrant_max = [&](int x0, uint64_t columns, int y, int sy, const Target& t, float best,
                          float enough) {
    const float best2_in = best > 0.0f ? best * best : 0.0f;
    const float enough2 = enough * enough;
    // Below kNearlyOne the search may stop early; at it, only on a dot within 1e-6 of 1, which
    // is not worth a test per row.
    const bool may_stop = enough < kNearlyOne;
    Floats best2 = Splat(best2_in);
    float row_best2 = best2_in, single_best2 = 0.0f;
    for (int dy = 0; dy <= r; ++dy) {
      const int yy = y + sy * dy;
      if (yy < 0 || yy >= h) break;
      const ptrdiff_t start = static_cast<ptrdiff_t>(yy) * w + x0;
      uint64_t nearer = 0;
      for (int g = 0; g <= r; g += kLanes) {
        nearer |= static_cast<uint64_t>(LaneBits(Load(ranges + start + g) < t.nearer4)) << g;
      }
      nearer &= columns;
      if (nearer == 0) continue;
      if ((nearer & (nearer - 1)) == 0) {  // one pixel: no vector work
        single_best2 = std::max(single_best2, squared_dot(t, start + __builtin_ctzll(nearer)));
        if (may_stop && single_best2 > 0.0f && single_best2 >= enough2) break;
        continue;
      }
      // (A group with a pixel in the image lies within 3 pixels of it: inside the padding.)
      for (int g = 0; g <= r; g += kLanes) {
        const uint64_t lanes = nearer >> g;
        if ((lanes & 0xF) == 0) continue;
        best2 = Max(squared_dots(t, start + g, LanesOf(lanes)), best2);
      }
      if (may_stop) {
        row_best2 = std::max(HorizontalMax(best2), single_best2);
        if (row_best2 > 0.0f && row_best2 >= enough2) break;
      }
    }
    row_best2 = std::max(HorizontalMax(best2), single_best2);
    return row_best2 > best2_in ? std::sqrt(row_best2) : best;
  };
  // The pixels are tested in blocks of consecutive pixels (rows), on OpenMP's threads; each
  // block's hidden pixels are joined in block order, so the result does not depend on the threads.
  auto test_pixels = [&](auto&& test_block) {
    AppendInBlockOrder(static_cast<int64_t>(touched_.size()), kPixelsPerBlock, test_block, &hidden_,
                       &hidden_blocks_);
  };
  hidden_.clear();
  if (bound_decides) {
    // Row y + r of `span` (y in [-r, h)) is the OR of the bitmap's rows y to y + r (those in the
    // image): one test of it tells whether a quadrant window is empty.
    span_.assign(static_cast<size_t>(h + r) * words_per_row_ + 1, 0);
    for (int y = -r; y < h; ++y) {
      uint64_t* out = span_.data() + static_cast<size_t>(y + r) * words_per_row_;
      for (int yy = std::max(0, y); yy <= std::min(h - 1, y + r); ++yy) {
        const uint64_t* in = bits + static_cast<size_t>(yy) * words_per_row_;
        for (int word = 0; word < words_per_row_; ++word) out[word] |= in[word];
      }
    }
    // Whether the quadrant window (sx, sy) of (x, y) holds no pixel but (x, y): then its maximum
    // is -1 and v is visible. (Column x is tested over one row more than the window: a test
    // that may say "not empty" wrongly, never "empty".)
    auto span_row = [&](int y0) {
      return span_.data() + static_cast<size_t>(y0 + r) * words_per_row_;
    };
    auto quadrant_empty = [&](int x, int y, int sx, int sy) {
      const int x0 = sx > 0 ? x + 1 : std::max(0, x - r),
                x1 = sx > 0 ? std::min(w - 1, x + r) : x - 1;
      const int top = sy > 0 ? y : y - r;  // first row of the window
      if (x0 <= x1 && columns_of(span_row(top), x0, x1) != 0) return false;
      const int next = y + sy;  // column x, rows after y
      if (next < 0 || next >= h) return true;
      return columns_of(span_row(sy > 0 ? next : next - r), x, x) == 0;
    };
    // The window's columns, read four at a time, as one segment of 2r + 1 columns from x - r
    // (up to r = 31) or as two of r + 1 from x - r and from x; bit j of a segment's masks is its
    // column j.
    const bool one_segment = 2 * r + 1 <= 64;
    const int num_segments = one_segment ? 1 : 2;
    const int counts[2] = {one_segment ? 2 * r + 1 : r + 1, r + 1};
    const int groups[2] = {(counts[0] + kLanes - 1) / kLanes, (counts[1] + kLanes - 1) / kLanes};
    // The columns of each segment in the left half (x - r to x) and in the right half (x to
    // x + r) of the window.
    const uint64_t left_columns[2] = {LowBits(r + 1), 0};
    const uint64_t right_columns[2] = {one_segment ? LowBits(2 * r + 1) & ~LowBits(r) : 0,
                                       LowBits(r + 1)};
    const float inf = std::numeric_limits<float>::infinity();
    const Floats inf4 = Splat(inf);
    // v's own column in each segment (column r of the first, 0 of the second): its group, and a
    // vector that is +inf in its lane, 0 elsewhere (v is not its own neighbour).
    const int self_group[2] = {r / kLanes, 0};
    const Floats self[2] = {Keep(lane_index == Mask{0, 0, 0, 0} + r % kLanes, inf4),
                            Keep(lane_index == Mask{0, 0, 0, 0}, inf4)};
    // Per segment and group: +inf in the lanes outside the left (right) half, 0 in the others, so
    // that a lane-wise maximum with the ranges keeps the half's; for a point away from the
    // image's sides, and for one near them (also +inf outside the image).
    constexpr int kMaxGroups = 64 / kLanes;  // a segment has at most 64 columns
    static_assert(kMaxGroups * kLanes >= kMaxRadius + 1, "a half window fits one segment");
    Floats not_left[2][kMaxGroups], not_right[2][kMaxGroups];
    auto outside_lanes = [&](uint64_t columns, int g) {
      return Keep(~LanesOf(columns >> (kLanes * g)), inf4);
    };
    for (int s = 0; s < num_segments; ++s) {
      for (int g = 0; g < groups[s]; ++g) {
        not_left[s][g] = outside_lanes(left_columns[s], g);
        not_right[s][g] = outside_lanes(right_columns[s], g);
      }
    }
    // The minimum of the four vectors' lanes, one vector each: (min a, min b, min c, min d).
    auto lane_minima = [](Floats a, Floats b, Floats c, Floats d) {
      const Floats ab =
          Min(__builtin_shufflevector(a, b, 0, 4, 1, 5), __builtin_shufflevector(a, b, 2, 6, 3, 7));
      const Floats cd =
          Min(__builtin_shufflevector(c, d, 0, 4, 1, 5), __builtin_shufflevector(c, d, 2, 6, 3, 7));
      return Min(__builtin_shufflevector(ab, cd, 0, 1, 4, 5),
                 __builtin_shufflevector(ab, cd, 2, 3, 6, 7));
    };

    // Quadrant k has the signs sx = 1 - 2 (k / 2), sy = 1 - 2 (k % 2): (+,+), (+,-), (-,+), (-,-).
    test_pixels([&](int64_t begin, int64_t end, std::vector<int>& hidden_ids) {
      // The masks of a point near a side of the image (each block its own).
      Floats side_not_left[2][kMaxGroups], side_not_right[2][kMaxGroups];
      for (int64_t i = begin; i < end; ++i) {
        const int x = touched_[i].x, y = touched_[i].y;
        if (quadrant_empty(x, y, 1, 1) || quadrant_empty(x, y, 1, -1) ||
            quadrant_empty(x, y, -1, 1) || quadrant_empty(x, y, -1, -1)) {
          continue;
        }
        const int id = y * w + x;
        const Eigen::Vector3f v = point_at(id);
        const float v_range = range_at(id);
        const Floats nearer4 = Splat(v_range * nearer_factor);
        const int x0[2] = {x - r, x};
        // The left and right halves' columns inside the image.
        const uint64_t left_inside =
            LowBits(std::min(r, w - 1 - x + r) + 1) & ~LowBits(std::max(0, r - x));
        const uint64_t right_inside = LowBits(std::min(r, w - 1 - x) + 1);
        const Floats(*outside_left)[kMaxGroups] = not_left;
        const Floats(*outside_right)[kMaxGroups] = not_right;
        if (x < r || x + r >= w) {  // near a side of the image
          for (int s = 0; s < num_segments; ++s) {
            const uint64_t inside =
                ~LowBits(x0[s] < 0 ? -x0[s] : 0) & LowBits(std::min(counts[s], w - x0[s]));
            for (int g = 0; g < groups[s]; ++g) {
              side_not_left[s][g] = outside_lanes(left_columns[s] & inside, g);
              side_not_right[s][g] = outside_lanes(right_columns[s] & inside, g);
            }
          }
          outside_left = side_not_left;
          outside_right = side_not_right;
        }
        // Each quadrant's smallest neighbour range: lane-wise minima over the rows above v, v's
        // row and the rows below, for the left and the right half.
        Floats up_left = inf4, up_right = inf4, mid_left = inf4, mid_right = inf4;
        Floats down_left = inf4, down_right = inf4;
        auto add_row = [&](int yy, Floats& left, Floats& right) {
          for (int s = 0; s < num_segments; ++s) {
            const float* row = ranges + static_cast<ptrdiff_t>(yy) * w + x0[s];
            for (int g = 0; g < groups[s]; ++g) {
              Floats range = Load(row + kLanes * g);
              if (yy == y && g == self_group[s]) range = Max(range, self[s]);
              left = Min(left, Max(range, outside_left[s][g]));
              right = Min(right, Max(range, outside_right[s][g]));
            }
          }
        };
        for (int yy = std::max(0, y - r); yy < y; ++yy) add_row(yy, up_left, up_right);
        add_row(y, mid_left, mid_right);
        for (int yy = y + 1; yy <= std::min(h - 1, y + r); ++yy) add_row(yy, down_left, down_right);
        const Floats mins = lane_minima(Min(down_right, mid_right), Min(up_right, mid_right),
                                        Min(down_left, mid_left), Min(up_left, mid_left));
        // A quadrant without a nearer neighbour has a maximum <= 0: v is visible.
        if (LaneBits(mins < nearer4) != 0xF) continue;
        // Lower bounds of the four maxima from the nearest neighbours' ranges.
        Floats range_bounds = zero;
        for (size_t i = 0; i < levels_.size(); ++i) {
          range_bounds =
              Select(mins < Splat(v_range * level_factors_[i]), Splat(levels_[i]), range_bounds);
        }
        if ((range_bounds[0] + range_bounds[1]) + (range_bounds[2] + range_bounds[3]) >=
            threshold) {
          hidden_ids.push_back(id);
          continue;
        }

        const Eigen::Vector3f to_camera = -v / v_range;
        const Target t{v,
                       to_camera,
                       Splat(v.x()),
                       Splat(v.y()),
                       Splat(v.z()),
                       Splat(to_camera.x()),
                       Splat(to_camera.y()),
                       Splat(to_camera.z()),
                       nearer4};
        // The quadrants are searched from the smallest bound up: one whose maximum is <= 0 proves
        // visibility.
        float lower[4];
        for (int k = 0; k < 4; ++k) lower[k] = range_bounds[k];
        int order[4] = {0, 1, 2, 3};
        for (int i = 1; i < 4; ++i) {  // insertion sort
          for (int j = i; j > 0 && lower[order[j]] < lower[order[j - 1]]; --j) {
            std::swap(order[j], order[j - 1]);
          }
        }
        float rest = lower[0] + lower[1] + lower[2] + lower[3];  // bounds of quadrants not scanned
        float sum = 0.0f;  // maxima (or bounds that decided) of scanned quadrants
        bool hidden = false;
        for (int n = 0; n < 4; ++n) {
          const int k = order[n];
          rest -= lower[k];
          // The rest are sorted: all positive if the next one is.
          const bool rest_positive = n == 3 || lower[order[n + 1]] > 0.0f;
          float best = lower[k];
          // Enough for "hidden" given the bounds of the quadrants still to come.
          const float target = threshold - sum - rest;
          // (At least the smallest positive float: a quadrant is scanned until a positive dot.)
          const float enough =
              rest_positive ? std::clamp(target, std::numeric_limits<float>::min(), kNearlyOne)
                            : kNearlyOne;
          if (best <= 0.0f || best < enough) {
            const bool right = k < 2;
            best = quadrant_max(right ? x : x - r, right ? right_inside : left_inside, y,
                                k % 2 == 0 ? 1 : -1, t, best, enough);
          }
          if (best <= 0.0f) break;  // this quadrant's maximum is <= 0: visible
          sum += best;
          if (rest_positive && sum + rest >= threshold) {
            hidden = true;  // every maximum is at least its (positive) bound
            break;
          }
          if (sum + (3 - n) < threshold) break;  // cannot reach the threshold any more
        }
        if (hidden) hidden_ids.push_back(id);
      }
    });
  } else {
    test_pixels([&](int64_t begin, int64_t end, std::vector<int>& hidden_ids) {
      for (int64_t i = begin; i < end; ++i) {
        const int x = touched_[i].x, y = touched_[i].y;
        const int id = y * w + x;
        const Eigen::Vector3f v = point_at(id);
        const Eigen::Vector3f to_camera = -v / range_at(id);
        float sum = 0.0f;
        int quadrant = 0;
        for (const auto& [sx, sy] : {std::pair{1, 1}, {1, -1}, {-1, 1}, {-1, -1}}) {
          // Every neighbour counts; an empty quadrant gives -1.
          float best = -1.0f;
          const float enough = quadrant == 3 ? threshold - sum : kNearlyOne;
          for_each_in_quadrant(
              x, y, sx, sy, [&] { return best < enough; },
              [&](int c) {
                if (c == id) return;
                const Eigen::Vector3f d = point_at(c) - v;
                const float n2 = d.squaredNorm();
                if (n2 > 0.0f) best = std::max(best, d.dot(to_camera) / std::sqrt(n2));
              });
          sum += best;
          ++quadrant;
          if (sum + (4 - quadrant) < threshold) break;  // cannot reach the threshold any more
        }
        if (quadrant == 4 && sum >= threshold) hidden_ids.push_back(id);
      }
    });
  }
  auto* depth = image_.depth_m.ptr<float>();
  auto* index_w = image_.index.ptr<int32_t>();
  for (int id : hidden_) {
    depth[id] = 0.0f;
    index_w[id] = -1;
  }
}

}  // namespace lhmap
