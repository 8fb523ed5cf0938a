#include "lhmap/core/projection.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#elif defined(__aarch64__)
#include <arm_neon.h>
#endif
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/io.h"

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
// Lane-wise maximum of numbers (no NaN).
Floats Max(Floats a, Floats b) {
#if defined(__SSE2__)
  return _mm_max_ps(a, b);
#elif defined(__aarch64__)
  return vmaxq_f32(a, b);
#else
  const Mask a_larger = a > b;
  return reinterpret_cast<Floats>((a_larger & reinterpret_cast<Mask>(a)) |
                                  (~a_larger & reinterpret_cast<Mask>(b)));
#endif
}
// Square roots of non-negative values.
Floats Sqrt(Floats v) {
#if defined(__SSE2__)
  return _mm_sqrt_ps(v);
#elif defined(__aarch64__)
  return vsqrtq_f32(v);
#else
  for (int i = 0; i < kLanes; ++i) v[i] = std::sqrt(v[i]);
  return v;
#endif
}
float HorizontalMax(Floats v) { return std::max(std::max(v[0], v[1]), std::max(v[2], v[3])); }

}  // namespace

void ProjectionOptions::Check() const {
  CheckInRange("min_depth_m", min_depth_m, 1e-6, 1e6);
  CheckInRange("max_depth_m", max_depth_m, min_depth_m, 1e6);
  CheckInRange("occlusion_radius_px", occlusion_radius_px, 1, 50);
  CheckInRange("occlusion_threshold", occlusion_threshold, 0.0, 4.0);
}

DepthProjector::DepthProjector(const PinholeCamera& camera, const ProjectionOptions& options)
    : options_(options) {
  options_.Check();
  if (camera.width <= 0 || camera.height <= 0) {
    throw std::invalid_argument("projection camera size must be positive");
  }
  image_.camera = camera;
  image_.depth_m = cv::Mat::zeros(camera.height, camera.width, CV_32F);
  image_.index = cv::Mat(camera.height, camera.width, CV_32S, cv::Scalar(-1));
  if (options_.occlusion_filter) {
    records_.assign(4 * (static_cast<size_t>(camera.width) * camera.height + 2 * kLanes), 0.0f);
    words_per_row_ = (camera.width + 63) / 64;
    bits_.assign(static_cast<size_t>(words_per_row_) * camera.height + 1, 0);
  }
}

const DepthImage& DepthProjector::Project(const std::vector<Eigen::Vector3f>& points) {
  const int w = image_.camera.width, h = image_.camera.height;
  auto* depth = image_.depth_m.ptr<float>();
  auto* index = image_.index.ptr<int32_t>();
  for (int id : touched_) {
    depth[id] = 0.0f;
    index[id] = -1;
  }
  if (options_.occlusion_filter) {
    for (int id : touched_) {
      records_[4 * (kLanes + id) + 3] = 0.0f;
      bits_[(id / w) * words_per_row_ + (id % w) / 64] = 0;
    }
  }
  touched_.clear();
  const float fx = static_cast<float>(image_.camera.fx), fy = static_cast<float>(image_.camera.fy);
  const float cx = static_cast<float>(image_.camera.cx), cy = static_cast<float>(image_.camera.cy);
  const float min_z = static_cast<float>(options_.min_depth_m);
  const float max_z = static_cast<float>(options_.max_depth_m);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!(p.z() >= min_z && p.z() <= max_z)) continue;  // also drops NaN
    const float inv_z = 1.0f / p.z();
    const float u = fx * p.x() * inv_z + cx, v = fy * p.y() * inv_z + cy;
    if (!(u >= -0.5f && v >= -0.5f && u < w - 0.5f && v < h - 0.5f)) continue;
    const int iu = static_cast<int>(u + 0.5f), iv = static_cast<int>(v + 0.5f);
    const int id = iv * w + iu;
    if (index[id] < 0) {
      touched_.push_back(id);
    } else if (depth[id] <= p.z()) {
      continue;
    }
    depth[id] = p.z();
    index[id] = static_cast<int32_t>(i);
  }
  if (options_.occlusion_filter) OcclusionFilter(points);
  image_.occupied.clear();
  for (int id : touched_) {
    if (index[id] >= 0) image_.occupied.emplace_back(id % w, id / w);
  }
  return image_;
}

void DepthProjector::OcclusionFilter(const std::vector<Eigen::Vector3f>& points) {
  // CMRNet's visibility test: for point v, in each of the four (r+1)x(r+1) quadrant windows take
  // the largest dot((c - v) / |c - v|, -v / |v|) over neighbours c; v is hidden when the four
  // maxima sum to at least the threshold (neighbours in every direction lie towards the camera).
  //
  // Shortcuts. An empty quadrant contributes -1 (CMRNet's initial value). Within the window all
  // rays are within theta = atan(r sqrt(2) / f) of v's, so a neighbour can only have a positive
  // dot if |c| < |v| / cos(theta); when a quadrant has no such neighbour its maximum is <= 0, and
  // with a threshold >= 3 the sum cannot reach it (each maximum is <= 1).
  // With a threshold >= 3: every point is first tested for an empty quadrant (ORs of r + 1
  // bitmap rows, one word test per quadrant), the 8 nearest neighbours give lower bounds of
  // the four maxima, the quadrants are searched smallest bound first, four pixels of a window row
  // at a time, and a search stops once the bounds decide. Otherwise a quadrant's scan stops once
  // its maximum is within 1e-6 of 1, and the last quadrant's once the sum reaches the threshold
  // (docs/maps.md, "Projection").
  const int w = image_.camera.width, h = image_.camera.height, r = options_.occlusion_radius_px;
  const float threshold = static_cast<float>(options_.occlusion_threshold);
  const auto* index = image_.index.ptr<int32_t>();
  // Visit the pixels row by row (a counting sort of the touched pixels by row): the windows of
  // consecutive points then share cached rows of the per-pixel records.
  row_start_.assign(h + 1, 0);
  for (int id : touched_) ++row_start_[id / w + 1];
  for (int y = 0; y < h; ++y) row_start_[y + 1] += row_start_[y];
  by_row_.resize(touched_.size());
  for (int id : touched_) {
    const int y = id / w;
    by_row_[row_start_[y]++] = {id - y * w, y};
  }
  float* records = records_.data() + 4 * kLanes;
  auto point_at = [&](int c) { return Eigen::Map<const Eigen::Vector3f>(records + 4 * c); };
  auto range_at = [&](int c) { return records[4 * c + 3]; };
  for (const auto& [x, y] : by_row_) {
    const int id = y * w + x;
    const Eigen::Vector3f& p = points[index[id]];
    float* record = records + 4 * id;
    record[0] = p.x();
    record[1] = p.y();
    record[2] = p.z();
    record[3] = p.norm();
    bits_[y * words_per_row_ + x / 64] |= 1ull << (x % 64);
  }
  const double f_min = std::min(image_.camera.fx, image_.camera.fy);
  const float nearer_factor =
      static_cast<float>(1.0 / std::cos(std::atan(r * std::sqrt(2.0) / f_min))) + 1e-6f;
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
  // Whether row y has an occupied pixel in [x0, x1].
  auto row_has = [&](int y, int x0, int x1) {
    return columns_of(bits + static_cast<size_t>(y) * words_per_row_, x0, x1) != 0;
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
    float nearer;
    Floats vx, vy, vz, ux, uy, uz, nearer4;
  };
  const Floats zero = Splat(0.0f);
  // For the 4 pixels from pixel c: the squared dot (dot^2 / |d|^2) of neighbours with a positive
  // dot, 0 for the others (empty, farther, beside, v itself, or a lane not in `lanes`).
  auto squared_dots = [&](const Target& t, size_t c, Mask lanes) {
    // Four (x, y, z, range) records, transposed to one vector per coordinate.
    const float* first = records + 4 * c;
    const Floats r0 = Load(first), r1 = Load(first + 4), r2 = Load(first + 8),
                 r3 = Load(first + 12);
    const Floats xy01 = __builtin_shufflevector(r0, r1, 0, 4, 1, 5);
    const Floats xy23 = __builtin_shufflevector(r2, r3, 0, 4, 1, 5);
    const Floats zr01 = __builtin_shufflevector(r0, r1, 2, 6, 3, 7);
    const Floats zr23 = __builtin_shufflevector(r2, r3, 2, 6, 3, 7);
    const Floats dx = __builtin_shufflevector(xy01, xy23, 0, 1, 4, 5) - t.vx;
    const Floats dy = __builtin_shufflevector(xy01, xy23, 2, 3, 6, 7) - t.vy;
    const Floats dz = __builtin_shufflevector(zr01, zr23, 0, 1, 4, 5) - t.vz;
    const Floats range = __builtin_shufflevector(zr01, zr23, 2, 3, 6, 7);
    const Floats dot = dx * t.ux + dy * t.uy + dz * t.uz;
    const Floats n2 = dx * dx + dy * dy + dz * dz;
    const Mask valid = lanes & (range > zero) & (range < t.nearer4) & (dot > zero) & (n2 > zero);
    // (Lanes not valid may divide by 0; their result is dropped.)
    return Keep(valid, dot * dot / n2);
  };
  // The same for the one pixel c.
  auto squared_dot = [&](const Target& t, int c) {
    const float range = range_at(c);
    if (range <= 0.0f || range >= t.nearer) return 0.0f;
    const Eigen::Vector3f d = point_at(c) - t.v;
    const float dot = d.dot(t.to_camera), n2 = d.squaredNorm();
    return dot > 0.0f && n2 > 0.0f ? dot * dot / n2 : 0.0f;
  };
  const Mask lane_index = {0, 1, 2, 3};
  // The largest positive dot over the quadrant window of (x, y) with signs (sx, sy), or `best` if
  // none is larger, four pixels of a window row at a time; stops after a row once it reaches
  // `enough`. Squared dots are compared, one root at the end.
  auto quadrant_max = [&](int x, int y, int sx, int sy, const Target& t, float best, float enough) {
    const int x0 = sx > 0 ? x : std::max(0, x - r), x1 = sx > 0 ? std::min(w - 1, x + r) : x;
    const int columns = x1 - x0 + 1;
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
      // Occupancy of the window row: bit j for column x0 + j (a window is at most 51 wide).
      const uint64_t occupied = columns_of(bits + static_cast<size_t>(yy) * words_per_row_, x0, x1);
      if (occupied == 0) continue;
      const size_t start = static_cast<size_t>(yy) * w + x0;
      if ((occupied & (occupied - 1)) == 0) {  // one pixel: no vector work
        single_best2 = std::max(single_best2, squared_dot(t, start + __builtin_ctzll(occupied)));
        if (may_stop && single_best2 > 0.0f && single_best2 >= enough2) break;
        continue;
      }
      for (int g = 0; g < columns; g += kLanes) {
        if (((occupied >> g) & 0xF) == 0) continue;
        const Floats q = squared_dots(t, start + g, lane_index < Mask{0, 0, 0, 0} + (columns - g));
        best2 = Max(q, best2);
      }
      if (may_stop) {
        row_best2 = std::max(HorizontalMax(best2), single_best2);
        if (row_best2 > 0.0f && row_best2 >= enough2) break;
      }
    }
    row_best2 = std::max(HorizontalMax(best2), single_best2);
    return row_best2 > best2_in ? std::sqrt(row_best2) : best;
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

    // Quadrant k has the signs sx = 1 - 2 (k / 2), sy = 1 - 2 (k % 2): (+,+), (+,-), (-,+), (-,-).
    for (const auto& [x, y] : by_row_) {
      if (quadrant_empty(x, y, 1, 1) || quadrant_empty(x, y, 1, -1) ||
          quadrant_empty(x, y, -1, 1) || quadrant_empty(x, y, -1, -1)) {
        continue;
      }
      const int id = y * w + x;
      const Eigen::Vector3f v = point_at(id);
      const float v_range = range_at(id);
      const float nearer = v_range * nearer_factor;
      const Eigen::Vector3f to_camera = -v / v_range;
      const Target t{v,
                     to_camera,
                     nearer,
                     Splat(v.x()),
                     Splat(v.y()),
                     Splat(v.z()),
                     Splat(to_camera.x()),
                     Splat(to_camera.y()),
                     Splat(to_camera.z()),
                     Splat(nearer)};
      // Lower bounds of the four maxima from the 8 neighbours (each neighbour on an axis lies in
      // two quadrants). Points behind a surface are usually decided here.
      float lower[4] = {0.0f, 0.0f, 0.0f, 0.0f};
      // Quadrants with the smallest bound first: one whose maximum is <= 0 proves visibility.
      int order[4] = {0, 1, 2, 3};
      const bool up = y > 0, down = y + 1 < h, left = x > 0, right = x + 1 < w;
      const int x0 = left ? x - 1 : x, x1 = right ? x + 1 : x;
      if ((up && row_has(y - 1, x0, x1)) || row_has(y, x0, x1) ||
          (down && row_has(y + 1, x0, x1))) {
        // Lanes 0, 1, 2: columns x - 1, x, x + 1 of rows y - 1, y, y + 1.
        const Mask lanes = {left ? -1 : 0, -1, right ? -1 : 0, 0};
        const Floats q_up = up ? squared_dots(t, id - w - 1, lanes) : zero;
        const Floats q_mid = squared_dots(t, id - 1, lanes);
        const Floats q_down = down ? squared_dots(t, id + w - 1, lanes) : zero;
        // Quadrant k's neighbours: (+,+) right, down-right, down; (+,-) right, up-right, up;
        // (-,+) left, down-left, down; (-,-) left, up-left, up.
        const Floats beside = __builtin_shufflevector(q_mid, q_mid, 2, 2, 0, 0);
        const Floats diagonal = __builtin_shufflevector(q_down, q_up, 2, 6, 0, 4);
        const Floats vertical = __builtin_shufflevector(q_down, q_up, 1, 5, 1, 5);
        const Floats bounds = Sqrt(Max(beside, Max(diagonal, vertical)));
        for (int k = 0; k < 4; ++k) lower[k] = bounds[k];
      }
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
        const float enough = rest_positive
                                 ? std::clamp(target, std::numeric_limits<float>::min(), kNearlyOne)
                                 : kNearlyOne;
        if (best <= 0.0f || best < enough) {
          best = quadrant_max(x, y, k < 2 ? 1 : -1, k % 2 == 0 ? 1 : -1, t, best, enough);
        }
        if (best <= 0.0f) break;  // this quadrant's maximum is <= 0: visible
        sum += best;
        if (rest_positive && sum + rest >= threshold) {
          hidden = true;  // every maximum is at least its (positive) bound
          break;
        }
        if (sum + (3 - n) < threshold) break;  // cannot reach the threshold any more
      }
      if (hidden) hidden_.push_back(id);
    }
  } else {
    for (const auto& [x, y] : by_row_) {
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
      if (quadrant == 4 && sum >= threshold) hidden_.push_back(id);
    }
  }
  auto* depth = image_.depth_m.ptr<float>();
  auto* index_w = image_.index.ptr<int32_t>();
  for (int id : hidden_) {
    depth[id] = 0.0f;
    index_w[id] = -1;
  }
}

DepthImage ProjectPoints(const std::vector<Eigen::Vector3f>& points_in_cam,
                         const PinholeCamera& camera, const ProjectionOptions& options) {
  DepthProjector projector(camera, options);
  return projector.Project(points_in_cam);
}

cv::Mat EncodeKittiDepth(const cv::Mat& depth_m) {
  cv::Mat out(depth_m.size(), CV_16U);
  for (int v = 0; v < depth_m.rows; ++v) {
    for (int u = 0; u < depth_m.cols; ++u) {
      const float d = depth_m.at<float>(v, u);
      out.at<uint16_t>(v, u) =
          d > 0.0f ? static_cast<uint16_t>(std::clamp(std::lround(d * 256.0f), 1l, 65535l)) : 0;
    }
  }
  return out;
}

void WriteKittiDepthPng(const std::string& path, const cv::Mat& depth_m) {
  WritePng(path, EncodeKittiDepth(depth_m));
}

cv::Mat DrawDepthOverlay(const cv::Mat& image_bgr, const DepthImage& depth, double max_depth_m,
                         int dot_radius_px) {
  cv::Mat out = image_bgr.clone();
  // Near red to far blue, as in the paper's qualitative figure.
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<uchar>(i) = static_cast<uchar>(i);
  cv::Mat colours;
  cv::applyColorMap(lut, colours, cv::COLORMAP_JET);
  for (const cv::Point& p : depth.occupied) {
    const float d = depth.depth_m.at<float>(p);
    const int level = 255 - static_cast<int>(std::clamp(d / max_depth_m, 0.0, 1.0) * 255.0);
    const cv::Vec3b c = colours.at<cv::Vec3b>(0, level);
    cv::circle(out, p, dot_radius_px, cv::Scalar(c[0], c[1], c[2]), cv::FILLED, cv::LINE_8);
  }
  return out;
}

double AlignmentScore(const cv::Mat& image_bgr, const DepthImage& depth,
                      const AlignmentScoreOptions& o) {
  // Edge strength: the grey image's gradient magnitude, smoothed so that the score changes
  // smoothly with the pose, scaled by its 99th percentile into [0, 1].
  cv::Mat gray, gx, gy, magnitude;
  cv::cvtColor(image_bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(gray, CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), 1.0);
  cv::Sobel(gray, gx, CV_32F, 1, 0);
  cv::Sobel(gray, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, magnitude);
  cv::GaussianBlur(magnitude, magnitude, cv::Size(0, 0), o.edge_sigma_px);
  std::vector<float> values(magnitude.begin<float>(), magnitude.end<float>());
  const size_t p99 = values.size() * 99 / 100;
  std::nth_element(values.begin(), values.begin() + p99, values.end());
  const float scale = values.empty() || values[p99] <= 0.0f ? 1.0f : 1.0f / values[p99];

  const int r = o.discontinuity_radius_px, w = depth.depth_m.cols, h = depth.depth_m.rows;
  double sum = 0.0, weight = 0.0, all_sum = 0.0;
  for (const cv::Point& p : depth.occupied) {
    const float z = depth.depth_m.at<float>(p);
    all_sum += std::min(1.0f, magnitude.at<float>(p) * scale);
    // Largest relative depth step to a farther neighbour in the same row (+-1): a surface seen at
    // a grazing angle, like the road, changes depth quickly along columns but not along rows.
    float jump = 0.0f;
    cv::Point far_side = p;
    for (int dy = -1; dy <= 1; ++dy) {
      const int y = p.y + dy;
      if (y < 0 || y >= h) continue;
      const float* row = depth.depth_m.ptr<float>(y);
      for (int dx = -r; dx <= r; ++dx) {
        const int x = p.x + dx;
        if (x < 0 || x >= w || row[x] <= z) continue;
        const float j = (row[x] - z) / row[x];
        if (j > jump) {
          jump = j;
          far_side = cv::Point(x, y);
        }
      }
    }
    if (jump < o.min_relative_jump) continue;
    // The occluding contour lies between the near point and the far one: sample the edge strength
    // half-way, so that neither side of the contour is favoured.
    const cv::Point2f mid(0.5f * (p.x + far_side.x), 0.5f * (p.y + far_side.y));
    cv::Mat sample;
    cv::getRectSubPix(magnitude, cv::Size(1, 1), mid, sample);
    sum += jump * std::min(1.0f, sample.at<float>(0) * scale);
    weight += jump;
  }
  if (weight <= 0.0 || all_sum <= 0.0) return 0.0;
  return (sum / weight) / (all_sum / depth.occupied.size());
}

}  // namespace lhmap
