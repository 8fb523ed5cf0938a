#include "lhmap/solver/edge_align.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "lhmap/core/config.h"
#include "lhmap/core/parallel.h"
#include "lhmap/core/row_major.h"
#include "lhmap/solver/costs.h"
#include "lhmap/solver/refine.h"

namespace lhmap {

void EdgeAlignOptions::Check() const {
  CheckInRange("edge_alignment.pre_blur_sigma_px", pre_blur_sigma_px, 0.0, 20.0);
  CheckInRange("edge_alignment.canny_low", canny_low, 0.0, 1e4);
  CheckInRange("edge_alignment.canny_high", canny_high, canny_low, 1e4);
  CheckPositive("edge_alignment.truncate_px", truncate_px);
  if (blur_sigmas_px.empty()) {
    throw std::invalid_argument("edge_alignment.blur_sigmas_px must name at least one solve");
  }
  for (double s : blur_sigmas_px) CheckInRange("edge_alignment.blur_sigmas_px[]", s, 0.0, 50.0);
  CheckInRange("edge_alignment.intensity_step", intensity_step, 0.0, 1e6);
  CheckInRange("edge_alignment.pair_reach_u_px", pair_reach_u_px, 0, 50);
  CheckInRange("edge_alignment.pair_reach_v_px", pair_reach_v_px, 0, 50);
  CheckInRange("edge_alignment.occlusion_window_px", occlusion_window_px, 1, 99);
  if (occlusion_window_px % 2 == 0) {
    throw std::invalid_argument("edge_alignment.occlusion_window_px must be odd, got " +
                                std::to_string(occlusion_window_px));
  }
  CheckInRange("edge_alignment.depth_tolerance", depth_tolerance, 0.0, 10.0);
  CheckPositive("edge_alignment.min_depth_m", min_depth_m);
  CheckInRange("edge_alignment.max_depth_m", max_depth_m, min_depth_m, 1e4);
  CheckPositive("edge_alignment.pixel_sigma_px", pixel_sigma_px);
  CheckPositive("edge_alignment.loss_scale_px", loss_scale_px);
  CheckPositive("edge_alignment.prior_sigma_t_m", prior_sigma_t_m);
  CheckPositive("edge_alignment.prior_sigma_r_deg", prior_sigma_r_deg);
  CheckInRange("edge_alignment.max_iterations", max_iterations, 1, 1000);
  CheckInRange("edge_alignment.min_points", min_points, 1, 1e9);
  CheckInRange("edge_alignment.max_points", max_points, 0, 1e9);
  if (max_points > 0 && max_points < min_points) {
    throw std::invalid_argument("edge_alignment.max_points (" + std::to_string(max_points) +
                                ") must be 0 or at least min_points (" +
                                std::to_string(min_points) + ")");
  }
  CheckPositive("edge_alignment.max_step_m", max_step_m);
  CheckPositive("edge_alignment.max_step_deg", max_step_deg);
  if (!depth_edges && !reflectance_edges) {
    throw std::invalid_argument(
        "edge_alignment: depth_edges and reflectance_edges are both false: no edge points");
  }
  CheckPositive("edge_alignment.depth_step", depth_step);
  CheckInRange("edge_alignment.depth_step_min_m", depth_step_min_m, 0.0, 1e3);
  CheckInRange("edge_alignment.contour_stride_px", contour_stride_px, 1, 100);
  CheckInRange("edge_alignment.min_contrast", min_contrast, 0.0, 1.0);
  CheckInRange("edge_alignment.contrast_shift_px", contrast_shift_px, 0.1, 100.0);
}

namespace {

// Above this cap the truncated transform's row step (2 floor(cap) + 1 candidates a pixel) costs
// more than OpenCV's exact transform of the whole image.
constexpr double kMaxRowSearchCapPx = 16.0;

// The exact Euclidean distance (pixels) from each pixel to the nearest edge pixel (non-zero in the
// CV_8U `edges`), capped at `cap`: what cv::distanceTransform (DIST_L2, DIST_MASK_PRECISE) of the
// non-edge mask followed by a min with `cap` gives, in two separable steps that look only `cap`
// pixels away. First each pixel's vertical distance to an edge in its column, capped at
// floor(cap) + 1 (a row sweep down and one up, in bytes, vectorised across the columns); then per
// row the least dx^2 + g(x + dx)^2 over |dx| <= floor(cap), since an edge within `cap` lies at
// most that far along either axis; the squared distance is an integer, its root a table's entry.
// Blocks of columns, then of rows, run on OpenMP's threads.
cv::Mat TruncatedEdgeDistance(const cv::Mat& edges, double cap) {
  const int h = edges.rows, w = edges.cols;
  cv::Mat distance(h, w, CV_32F);
  if (cap > kMaxRowSearchCapPx) {
    const cv::Mat not_edge = edges == 0;
    cv::distanceTransform(not_edge, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    cv::min(distance, cap, distance);
    return distance;
  }
  const int reach = static_cast<int>(std::floor(cap));
  const uint8_t beyond = static_cast<uint8_t>(reach + 1);  // a vertical distance that cannot count
  cv::Mat vertical(h, w, CV_8U);
  constexpr int64_t kColumnsPerBlock = 256, kRowsPerBlock = 32;
  ForEachBlock(w, kColumnsPerBlock, [&](int64_t, int64_t x0, int64_t x1) {
    // (Captured numbers copied to locals, which the stores below cannot alias: the loops then
    // vectorise.)
    const int n = static_cast<int>(x1 - x0);
    const uint8_t far = beyond;
    std::vector<uint8_t> run(static_cast<size_t>(n), far);
    // The rows down, then up: run[x] is the distance to the last edge seen in column x.
    auto sweep = [&](int y, bool first) {
      const uint8_t* __restrict e = edges.ptr<uint8_t>(y) + x0;
      uint8_t* __restrict g = vertical.ptr<uint8_t>(y) + x0;
      uint8_t* __restrict r = run.data();
      for (int x = 0; x < n; ++x) {
        const uint8_t next = static_cast<uint8_t>(r[x] + 1);
        const uint8_t v = e[x] != 0 ? 0 : (next < far ? next : far);
        r[x] = v;
        g[x] = first ? v : (v < g[x] ? v : g[x]);
      }
    };
    for (int y = 0; y < h; ++y) sweep(y, true);
    std::fill(run.begin(), run.end(), far);
    for (int y = h - 1; y >= 0; --y) sweep(y, false);
  });
  // min(sqrt(d2), cap) for every squared distance the row step can give.
  const int max_d2 = reach * reach + static_cast<int>(beyond) * beyond;
  std::vector<float> root(static_cast<size_t>(max_d2) + 1);
  for (int d2 = 0; d2 <= max_d2; ++d2) {
    root[d2] = std::min(std::sqrt(static_cast<float>(d2)), static_cast<float>(cap));
  }
  ForEachBlock(h, kRowsPerBlock, [&](int64_t, int64_t y0, int64_t y1) {
    const int width = w, max_dx = reach;
    const float* table = root.data();
    std::vector<int32_t> g2(static_cast<size_t>(width)), best(static_cast<size_t>(width));
    for (int64_t y = y0; y < y1; ++y) {
      const uint8_t* __restrict g = vertical.ptr<uint8_t>(static_cast<int>(y));
      int32_t* __restrict s = g2.data();
      int32_t* __restrict b = best.data();
      for (int x = 0; x < width; ++x) s[x] = b[x] = g[x] * g[x];
      for (int dx = 1; dx <= max_dx; ++dx) {
        const int32_t dx2 = dx * dx;
        // From the left (x - dx) and from the right (x + dx), where those columns exist.
        for (int x = dx; x < width; ++x) b[x] = std::min(b[x], s[x - dx] + dx2);
        for (int x = 0; x + dx < width; ++x) b[x] = std::min(b[x], s[x + dx] + dx2);
      }
      float* __restrict out = distance.ptr<float>(static_cast<int>(y));
      for (int x = 0; x < width; ++x) out[x] = table[b[x]];
    }
  });
  return distance;
}

}  // namespace

cv::Mat EdgeDistanceField(const EdgeAlignOptions& options, const cv::Mat& grey) {
  if (grey.type() != CV_8UC1 || grey.empty()) {
    throw std::invalid_argument("EdgeDistanceField: the image must be 8-bit grey");
  }
  // Into a Mat of its own: a copy of `grey`'s header shares its pixels, and blurring into it
  // would blur the caller's image in place (until 2026-12-19 it did).
  cv::Mat smooth;
  if (options.pre_blur_sigma_px > 0.0) {
    cv::GaussianBlur(grey, smooth, cv::Size(5, 5), options.pre_blur_sigma_px);
  } else {
    smooth = grey;
  }
  cv::Mat edges;
  cv::Canny(smooth, edges, options.canny_low, options.canny_high);
  return TruncatedEdgeDistance(edges, options.truncate_px);
}

namespace {

struct Projected {
  size_t index;
  int u, v;
  float z;
};

// Sorts the projections row-major by pixel, and within a pixel nearest first (at equal depth by
// the map point's x, y, z, then its intensity, so that duplicated points do not tie): the z-buffer,
// and the edge points found in this order and thinned in it (ThinOutEvenly), then do not depend on
// the map's point order. SortRowMajor, then a sort of each pixel's few.
void SortByPixel(const PinholeCamera& camera, const std::vector<Eigen::Vector3f>& points,
                 const std::vector<float>& intensity, std::vector<Projected>* projected) {
  std::vector<Projected> scratch;
  std::vector<int> counts;
  SortRowMajor(
      camera.width, camera.height, [](const Projected& p) { return p.u; },
      [](const Projected& p) { return p.v; }, projected, &scratch, &counts);
  std::vector<Projected>& all = *projected;
  auto comes_first = [&](const Projected& a, const Projected& b) {
    if (a.z != b.z) return a.z < b.z;
    const Eigen::Vector3f &pa = points[a.index], &pb = points[b.index];
    return std::tie(pa.x(), pa.y(), pa.z(), intensity[a.index]) <
           std::tie(pb.x(), pb.y(), pb.z(), intensity[b.index]);
  };
  for (size_t begin = 0, end = 0; begin < all.size(); begin = end) {
    end = begin + 1;
    while (end < all.size() && all[end].u == all[begin].u && all[end].v == all[begin].v) ++end;
    if (end - begin > 1) std::sort(all.begin() + begin, all.begin() + end, comes_first);
  }
}

std::vector<Projected> ProjectInto(const EdgeAlignOptions& o, const PinholeCamera& camera,
                                   const std::vector<Eigen::Vector3f>& points,
                                   const std::vector<float>& intensity,
                                   const Rigid3d& cam_from_map) {
  const Eigen::Matrix3f r = cam_from_map.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = cam_from_map.translation.cast<float>();
  std::vector<Projected> out;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f p = r * points[i] + t;
    if (!(p.z() > o.min_depth_m && p.z() < o.max_depth_m)) continue;
    const double u = camera.fx * p.x() / p.z() + camera.cx;
    const double v = camera.fy * p.y() / p.z() + camera.cy;
    const int ui = static_cast<int>(std::lround(u)), vi = static_cast<int>(std::lround(v));
    if (ui < 0 || vi < 0 || ui >= camera.width || vi >= camera.height) continue;
    out.push_back({i, ui, vi, p.z()});
  }
  SortByPixel(camera, points, intensity, &out);
  return out;
}

// The reflectance-edge points (EdgeAlignOptions::reflectance_edges), appended to `edge_points`:
// each visible point pairs with its nearest visible brighter partner on the same surface, and the
// pair's midpoint is the edge point. `nearest` and `owner` are the z-buffer and its points'
// indices into `projected`, `nearest_around` its erosion over the occlusion window.
void AppendReflectancePairs(const EdgeAlignOptions& o, const PinholeCamera& camera,
                            const std::vector<Eigen::Vector3f>& points_in_map,
                            const std::vector<float>& intensity,
                            const std::vector<Projected>& projected, const cv::Mat& nearest,
                            const cv::Mat& owner, const cv::Mat& nearest_around,
                            cv::Mat* seen_buffer, cv::Mat* brightest_buffer,
                            std::vector<Eigen::Vector3d>* edge_points) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::vector<char> visible(projected.size());
  // seen: the intensity of each pixel's nearest point where that point is visible, -inf
  // elsewhere; brightest: its maximum within a partner's reach, so that the points with no
  // bright enough partner (most) skip the search.
  cv::Mat& seen = *seen_buffer;
  seen.create(camera.height, camera.width, CV_32F);
  seen.setTo(cv::Scalar(-kInf));
  for (size_t k = 0; k < projected.size(); ++k) {
    const Projected& p = projected[k];
    visible[k] = p.z <= nearest_around.at<float>(p.v, p.u) * (1.0 + o.depth_tolerance) + 0.1;
    if (visible[k] && owner.at<int>(p.v, p.u) == static_cast<int>(k)) {
      seen.at<float>(p.v, p.u) = intensity[p.index];
    }
  }
  cv::Mat& brightest = *brightest_buffer;
  cv::dilate(seen, brightest,
             cv::Mat::ones(2 * o.pair_reach_v_px + 1, 2 * o.pair_reach_u_px + 1, CV_8U));
  // Each visible point pairs with its nearest brighter partner; the pair's midpoint is the edge
  // point (each pair once: from its darker side).
  // The candidates' offsets (du, dv), their squared distance, and their offset in the
  // (continuous) full-image buffers.
  struct Offset {
    int du, dv, d2;
    ptrdiff_t delta;
  };
  const ptrdiff_t width = camera.width;
  std::vector<Offset> offsets;
  for (int dv = -o.pair_reach_v_px; dv <= o.pair_reach_v_px; ++dv) {
    for (int du = -o.pair_reach_u_px; du <= o.pair_reach_u_px; ++du) {
      if (du != 0 || dv != 0) offsets.push_back({du, dv, du * du + dv * dv, dv * width + du});
    }
  }
  const float* seen_px = seen.ptr<float>();
  const float* nearest_px = nearest.ptr<float>();
  const int* owner_px = owner.ptr<int>();
  std::stable_sort(offsets.begin(), offsets.end(),
                   [](const Offset& a, const Offset& b) { return a.d2 < b.d2; });
  // The search runs in blocks of points on OpenMP's threads (core/parallel.h), each block's edge
  // points joined in block order: the same points in the same order on any number of threads.
  constexpr int64_t kPointsPerBlock = 2048;
  const int64_t n = static_cast<int64_t>(projected.size());
  auto search = [&](int64_t begin, int64_t end, std::vector<Eigen::Vector3d>& out) {
    for (int64_t k = begin; k < end; ++k) {
      if (!visible[k]) continue;
      const Projected& p = projected[k];
      const float brighter = intensity[p.index] + static_cast<float>(o.intensity_step);
      if (!(brightest.at<float>(p.v, p.u) > brighter)) continue;
      const float max_dz = static_cast<float>(o.depth_tolerance) * p.z + 0.1f;
      const ptrdiff_t at = static_cast<ptrdiff_t>(p.v) * width + p.u;
      // Whether the partner candidate `d` of p qualifies: brighter, and on the same surface.
      auto partners = [&](const Offset& d) {
        const ptrdiff_t i = at + d.delta;
        return seen_px[i] > brighter && std::abs(nearest_px[i] - p.z) <= max_dz;
      };
      int partner = -1;
      if (p.u >= o.pair_reach_u_px && p.u + o.pair_reach_u_px < camera.width &&
          p.v >= o.pair_reach_v_px && p.v + o.pair_reach_v_px < camera.height) {
        // Every candidate lies inside the image (most points): no bounds tests.
        for (const Offset& d : offsets) {  // nearest first: the first match is the partner
          if (partners(d)) {
            partner = owner_px[at + d.delta];
            break;
          }
        }
      } else {
        for (const Offset& d : offsets) {
          const int u = p.u + d.du, v = p.v + d.dv;
          if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
          if (partners(d)) {
            partner = owner_px[at + d.delta];
            break;
          }
        }
      }
      if (partner < 0) continue;
      out.push_back(
          0.5 * (points_in_map[p.index] + points_in_map[projected[partner].index]).cast<double>());
    }
  };
  AppendInBlockOrder(n, kPointsPerBlock, search, edge_points);
}

// The occluding contours of the visible map (EdgeAlignOptions::depth_edges), appended to `out`.
// `nearest_around` is the z-buffer eroded over the occlusion window; dilating it back gives the
// z-buffer's opening, in which a surface's own gaps hold its depth and only what shows through
// them is gone. A contour lies between two neighbouring pixels of that image whose depths both
// are finite and differ by more than the step.
void AppendContourPoints(const EdgeAlignOptions& o, const PinholeCamera& camera,
                         const cv::Mat& nearest_around, const Rigid3d& cam_from_map,
                         cv::Mat* opened, std::vector<Eigen::Vector3d>* out) {
  cv::dilate(nearest_around, *opened,
             cv::Mat::ones(o.occlusion_window_px, o.occlusion_window_px, CV_8U));
  const Rigid3d map_from_cam = cam_from_map.Inverse();
  const float step = static_cast<float>(o.depth_step);
  const float step_min = static_cast<float>(o.depth_step_min_m);
  // One point at the nearer depth on the ray through the midpoint (u, v) of the two pixels.
  auto add = [&](double u, double v, float near) {
    const Eigen::Vector3d in_cam((u - camera.cx) / camera.fx * near,
                                 (v - camera.cy) / camera.fy * near, near);
    out->push_back(map_from_cam * in_cam);
  };
  auto contour_between = [&](float a, float b, float* near) {
    if (!std::isfinite(a) || !std::isfinite(b)) return false;
    *near = std::min(a, b);
    return std::max(a, b) - *near > step * *near + step_min;
  };
  const int stride = o.contour_stride_px;
  for (int v = 0; v < opened->rows; ++v) {
    const float* row = opened->ptr<float>(v);
    const float* below = v + 1 < opened->rows ? opened->ptr<float>(v + 1) : nullptr;
    for (int u = 0; u < opened->cols; ++u) {
      float near = 0.0f;
      // Across the columns (a vertical contour): every stride-th row; across the rows: every
      // stride-th column.
      if (v % stride == 0 && u + 1 < opened->cols && contour_between(row[u], row[u + 1], &near)) {
        add(u + 0.5, v, near);
      }
      if (below != nullptr && u % stride == 0 && contour_between(row[u], below[u], &near)) {
        add(u, v + 0.5, near);
      }
    }
  }
}

}  // namespace

std::vector<Eigen::Vector3d> SelectEdgePoints(const EdgeAlignOptions& o,
                                              const PinholeCamera& camera,
                                              const std::vector<Eigen::Vector3f>& points_in_map,
                                              const std::vector<float>& intensity,
                                              const Rigid3d& cam_from_map) {
  if (intensity.size() != points_in_map.size()) {
    throw std::invalid_argument("SelectEdgePoints: " + std::to_string(intensity.size()) +
                                " intensities for " + std::to_string(points_in_map.size()) +
                                " points");
  }
  const std::vector<Projected> projected =
      ProjectInto(o, camera, points_in_map, intensity, cam_from_map);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Full-image buffers, kept per thread between calls: allocating and first touching them anew
  // in every call made the selection ~2.5x slower (edge_align_benchmark, docs/solver.md).
  struct Buffers {
    cv::Mat nearest, owner, nearest_around, seen, brightest, opened;
  };
  thread_local Buffers buffers;
  // The nearest point of each pixel (z-buffer), and which point it is.
  cv::Mat& nearest = buffers.nearest;
  cv::Mat& owner = buffers.owner;
  nearest.create(camera.height, camera.width, CV_32F);
  nearest.setTo(cv::Scalar(kInf));
  owner.create(camera.height, camera.width, CV_32S);
  owner.setTo(cv::Scalar(-1));
  for (size_t k = 0; k < projected.size(); ++k) {
    const Projected& p = projected[k];
    float& z = nearest.at<float>(p.v, p.u);
    if (p.z < z) {
      z = p.z;
      owner.at<int>(p.v, p.u) = static_cast<int>(k);
    }
  }
  // Visibility: a point is seen when no point in its neighbourhood is clearly nearer.
  cv::Mat& nearest_around = buffers.nearest_around;
  cv::erode(nearest, nearest_around,
            cv::Mat::ones(o.occlusion_window_px, o.occlusion_window_px, CV_8U));
  std::vector<Eigen::Vector3d> edge_points;
  if (o.reflectance_edges) {
    AppendReflectancePairs(o, camera, points_in_map, intensity, projected, nearest, owner,
                           nearest_around, &buffers.seen, &buffers.brightest, &edge_points);
  }
  if (o.depth_edges) {
    AppendContourPoints(o, camera, nearest_around, cam_from_map, &buffers.opened, &edge_points);
  }
  return edge_points;
}

namespace {

double MeanDistance(const cv::Mat& field, const PinholeCamera& camera,
                    const std::vector<Eigen::Vector3d>& points, const Rigid3d& cam_from_map,
                    double cap) {
  if (points.empty()) return 0.0;
  double sum = 0.0;
  for (const Eigen::Vector3d& x : points) {
    const Eigen::Vector3d p = cam_from_map * x;
    double d = cap;
    if (p.z() > kMinPointDepthM) {
      const Eigen::Vector2d uv = camera.Project(p);
      const int u = static_cast<int>(std::lround(uv.x())),
                v = static_cast<int>(std::lround(uv.y()));
      if (u >= 0 && v >= 0 && u < field.cols && v < field.rows) d = field.at<float>(v, u);
    }
    sum += d;
  }
  return sum / static_cast<double>(points.size());
}

// EdgeAlignOptions::min_contrast: one minus the mean distance at cam_from_map over the mean of the
// mean distances with the image shifted by contrast_shift_px each way (small turns about the
// camera's y and x axes move every point by about that many pixels).
double Contrast(const EdgeAlignOptions& o, const cv::Mat& field, const PinholeCamera& camera,
                const std::vector<Eigen::Vector3d>& points, const Rigid3d& cam_from_map,
                double distance_at_pose) {
  const double yaw = std::atan(o.contrast_shift_px / camera.fx);
  const double pitch = std::atan(o.contrast_shift_px / camera.fy);
  double shifted = 0.0;
  for (const Eigen::AngleAxisd& turn : {Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()),
                                        Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitY()),
                                        Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()),
                                        Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitX())}) {
    const Rigid3d turned =
        Rigid3d(Eigen::Quaterniond(turn), Eigen::Vector3d::Zero()) * cam_from_map;
    shifted += 0.25 * MeanDistance(field, camera, points, turned, o.truncate_px);
  }
  return shifted > 0.0 ? 1.0 - distance_at_pose / shifted : 0.0;
}

}  // namespace

ImageEdges PrepareImageEdges(const EdgeAlignOptions& options, const cv::Mat& grey) {
  ImageEdges edges;
  edges.field = EdgeDistanceField(options, grey);
  for (double sigma : options.blur_sigmas_px) {
    // Each from the unblurred field, into a Mat of its own (see EdgeDistanceField).
    cv::Mat blurred;
    if (sigma > 0.0) {
      cv::GaussianBlur(edges.field, blurred, cv::Size(0, 0), sigma);
    } else {
      blurred = edges.field;
    }
    if (!blurred.isContinuous()) blurred = blurred.clone();
    edges.blurred.push_back(blurred);
  }
  return edges;
}

EdgeAlignSummary AlignToImageEdges(const EdgeAlignOptions& options, const PinholeCamera& camera,
                                   const cv::Mat& grey,
                                   const std::vector<Eigen::Vector3f>& points_in_map,
                                   const std::vector<float>& intensity, Rigid3d* cam_from_map,
                                   const Matrix6d* start_covariance) {
  const auto t0 = std::chrono::steady_clock::now();
  options.Check();
  if (grey.type() != CV_8UC1 || grey.cols != camera.width || grey.rows != camera.height) {
    throw std::invalid_argument(
        "AlignToImageEdges: the image must be 8-bit grey of the camera's size " +
        std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  const ImageEdges edges = PrepareImageEdges(options, grey);
  EdgeAlignSummary summary = AlignToImageEdges(options, camera, edges, points_in_map, intensity,
                                               cam_from_map, start_covariance);
  summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

EdgeAlignSummary AlignToImageEdges(const EdgeAlignOptions& options, const PinholeCamera& camera,
                                   const ImageEdges& edges,
                                   const std::vector<Eigen::Vector3f>& points_in_map,
                                   const std::vector<float>& intensity, Rigid3d* cam_from_map,
                                   const Matrix6d* start_covariance) {
  const auto t0 = std::chrono::steady_clock::now();
  options.Check();
  if (edges.field.type() != CV_32FC1 || edges.field.cols != camera.width ||
      edges.field.rows != camera.height || edges.blurred.size() != options.blur_sigmas_px.size()) {
    throw std::invalid_argument(
        "AlignToImageEdges: the image's edges must be a float field of the camera's size " +
        std::to_string(camera.width) + "x" + std::to_string(camera.height) + " with " +
        std::to_string(options.blur_sigmas_px.size()) + " blurred fields (PrepareImageEdges)");
  }
  for (const cv::Mat& blurred : edges.blurred) {
    if (blurred.type() != CV_32FC1 || blurred.size() != edges.field.size() ||
        !blurred.isContinuous()) {
      throw std::invalid_argument(
          "AlignToImageEdges: a blurred field is not a continuous float field of the field's size");
    }
  }
  EdgeAlignSummary summary;
  auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  if (!IsFinite(*cam_from_map)) {
    summary.reason = "the start pose is not finite";
    return summary;
  }
  const Rigid3d start = *cam_from_map;
  // The distances and the contrast of the summary are measured on the last solve's field (what
  // the gate, min_contrast, was chosen with: docs/solver.md).
  const cv::Mat& field = edges.blurred.back();

  const double r = options.prior_sigma_r_deg * M_PI / 180.0, t = options.prior_sigma_t_m;
  Matrix6d prior_sqrt_information =
      (Vector6d() << 1 / r, 1 / r, 1 / r, 1 / t, 1 / t, 1 / t).finished().asDiagonal();
  if (options.prior_from_covariance && start_covariance != nullptr &&
      start_covariance->allFinite()) {
    const double trace_t = start_covariance->bottomRightCorner<3, 3>().trace();
    if (trace_t > 0.0) {
      const Matrix6d scaled = *start_covariance * (3.0 * t * t / trace_t);
      const Eigen::LLT<Matrix6d> llt(scaled.inverse());
      if (llt.info() == Eigen::Success && scaled.inverse().allFinite()) {
        prior_sqrt_information = llt.matrixU();
      }
    }
  }
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;

  PoseBlock block = ToPoseBlock(start);
  std::vector<Eigen::Vector3d> edge_points;
  for (const cv::Mat& blurred : edges.blurred) {
    const Rigid3d current = FromPoseBlock(block.data());
    edge_points = SelectEdgePoints(options, camera, points_in_map, intensity, current);
    if (static_cast<int>(edge_points.size()) < options.min_points) {
      summary.num_points = static_cast<int>(edge_points.size());
      summary.reason = "only " + std::to_string(edge_points.size()) + " edge points (need " +
                       std::to_string(options.min_points) + ")";
      summary.time_s = seconds();
      return summary;
    }
    ThinOutEvenly(options.max_points, &edge_points);  // evenly over the image (SortByPixel)
    const EdgeDistanceError::Grid grid(blurred.ptr<float>(), 0, blurred.rows, 0, blurred.cols);
    const EdgeDistanceError::Interpolator interpolator(grid);

    const ceres::CauchyLoss loss(options.loss_scale_px / options.pixel_sigma_px);
    ceres::Problem problem;
    problem.AddResidualBlock(
        new EdgeNormalCost(&interpolator, camera, options.pixel_sigma_px, edge_points, &loss),
        nullptr, block.data());
    problem.AddResidualBlock(PosePriorError::Create(start, prior_sqrt_information), nullptr,
                             block.data());
    problem.SetManifold(block.data(), NewPoseManifold());
    ceres::Solver::Summary ceres_summary;
    ceres::Solve(solver_options, &problem, &ceres_summary);
    if (!ceres_summary.IsSolutionUsable()) {
      summary.reason = "Ceres failed: " + ceres_summary.message;
      summary.time_s = seconds();
      return summary;
    }
  }
  const Rigid3d aligned = FromPoseBlock(block.data());
  const PoseError step = ComputePoseError(aligned, start);
  summary.num_points = static_cast<int>(edge_points.size());
  summary.step_m = step.translation_m;
  summary.step_deg = step.rotation_deg;
  summary.start_mean_distance_px =
      MeanDistance(field, camera, edge_points, start, options.truncate_px);
  summary.final_mean_distance_px =
      MeanDistance(field, camera, edge_points, aligned, options.truncate_px);
  summary.contrast =
      Contrast(options, field, camera, edge_points, aligned, summary.final_mean_distance_px);
  if (!IsFinite(aligned)) {
    summary.reason = "the aligned pose is not finite";
  } else if (step.translation_m > options.max_step_m || step.rotation_deg > options.max_step_deg) {
    summary.reason = "the alignment moved " + std::to_string(step.translation_m) + " m / " +
                     std::to_string(step.rotation_deg) + " deg (max " +
                     std::to_string(options.max_step_m) + " m / " +
                     std::to_string(options.max_step_deg) + " deg)";
  } else if (summary.contrast < options.min_contrast) {
    summary.reason = "the image's edges do not single out the aligned pose: contrast " +
                     std::to_string(summary.contrast) + " (min_contrast " +
                     std::to_string(options.min_contrast) + ")";
  } else {
    summary.aligned = true;
    *cam_from_map = aligned;
  }
  summary.time_s = seconds();
  return summary;
}

}  // namespace lhmap
