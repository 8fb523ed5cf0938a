#include "lhmap/nn/localizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "lhmap/core/config.h"
#include "lhmap/nn/pose_net.h"
#include "lhmap/nn/tensor_image.h"
#include "lhmap/nn/training_data.h"

namespace lhmap::nn {
namespace {

// The MLP prior's standard deviations in the tangent order [rotation (rad), translation (m)].
Vector6d PriorSigmas(const LocalizerOptions& o) {
  const double r = o.prior_sigma_r_deg * M_PI / 180.0, t = o.prior_sigma_t_m;
  return (Vector6d() << r, r, r, t, t, t).finished();
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void LocalizerOptions::Check() const {
  if (mode != "mlp" && mode != "ceres" && mode != "hybrid") {
    throw std::invalid_argument("localizer.mode must be mlp, ceres or hybrid, got '" + mode + "'");
  }
  CheckInRange("localizer.passes", passes, 1, 10);
  CheckInRange("localizer.first_solver_pass", first_solver_pass, 1, 10);
  if (models.empty() || (models.size() != 1 && static_cast<int>(models.size()) != passes)) {
    throw std::invalid_argument(
        "localizer.models must name one checkpoint (shared by all passes) or "
        "one per pass (" +
        std::to_string(passes) + "), got " + std::to_string(models.size()));
  }
  if (match_displacement.size() > 1 && static_cast<int>(match_displacement.size()) != passes) {
    throw std::invalid_argument(
        "localizer.match_displacement must be empty (the network's), one value (every pass) or "
        "one per pass (" +
        std::to_string(passes) + "), got " + std::to_string(match_displacement.size()));
  }
  for (const int r : match_displacement) {
    CheckInRange("localizer.match_displacement", r, 1, 32);
  }
  CheckInRange("localizer.coarse_passes", coarse_passes, 0, passes);
  CheckInRange("localizer.two_hypotheses_min_distance_m", two_hypotheses_min_distance_m, 0.0, 1e4);
  CheckInRange("localizer.resize_scale", resize_scale, 0.05, 4.0);
  CheckInRange("localizer.prior_sigma_t_m", prior_sigma_t_m, 1e-4, 100.0);
  CheckInRange("localizer.prior_sigma_r_deg", prior_sigma_r_deg, 1e-3, 180.0);
  CheckInRange("localizer.max_flow_px", max_flow_px, 0.1, 1e4);
  CheckInRange("localizer.max_correspondences", max_correspondences, 0, 100000000);
  CheckInRange("localizer.min_projected_points", min_projected_points, 6, 100000000);
  CheckInRange("localizer.max_pass_step_m", max_pass_step_m, 0.01, 1e4);
  CheckInRange("localizer.min_inlier_ratio", min_inlier_ratio, 0.0, 1.0);
  crop.Check();
  projection.Check();
  refiner.Check();
  edge_alignment.Check();
}

struct Localizer::Impl {
  LocalizerOptions options;
  PoseNetOptions network;
  std::string device;
  std::vector<PoseNet> nets;        // one per distinct checkpoint
  std::vector<size_t> net_of_pass;  // per pass: its network in `nets`
  PointMap map;
  std::unique_ptr<MapIndex> index;
  Rigid3d cam_from_velo;
};

Localizer::Localizer(const LocalizerOptions& options, const PoseNetOptions& network,
                     const TorchRuntimeOptions& runtime, PointMap lhmap,
                     const Rigid3d& cam_from_velo)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  network.Check();
  if (options.coarse_passes > 0 &&
      (network.flow_decoder != "match" || network.match_coarse_displacement <= 0)) {
    throw std::invalid_argument(
        "localizer.coarse_passes needs a network with a coarse matching level "
        "(network.flow_decoder match and network.match_coarse_displacement > 0)");
  }
  impl_->options = options;
  impl_->network = network;
  impl_->device = ConfigureTorchRuntime(runtime);
  // A checkpoint named for several passes is loaded once and shared by them.
  std::vector<std::string> loaded;
  for (int pass = 0; pass < options.passes; ++pass) {
    const std::string& path = options.models[options.models.size() == 1 ? 0 : pass];
    const auto it = std::find(loaded.begin(), loaded.end(), path);
    if (it != loaded.end()) {
      impl_->net_of_pass.push_back(static_cast<size_t>(it - loaded.begin()));
      continue;
    }
    PoseNet net(network);
    LoadCheckpoint(path, net);
    net->to(torch::Device(impl_->device));
    net->eval();
    impl_->net_of_pass.push_back(impl_->nets.size());
    impl_->nets.push_back(net);
    loaded.push_back(path);
  }
  impl_->map = std::move(lhmap);
  impl_->index = std::make_unique<MapIndex>(impl_->map);
  impl_->cam_from_velo = cam_from_velo;
}

Localizer::~Localizer() = default;

const LocalizerOptions& Localizer::options() const { return impl_->options; }
size_t Localizer::map_size() const { return impl_->map.size(); }
size_t Localizer::network_count() const { return impl_->nets.size(); }

LocalizationResult Localizer::Localize(const cv::Mat& image_bgr, const PinholeCamera& camera,
                                       const Rigid3d& cam_from_map_prior) {
  const LocalizerOptions& o = impl_->options;
  const PoseNetOptions& n = impl_->network;
  if (image_bgr.type() != CV_8UC3 || image_bgr.cols != camera.width ||
      image_bgr.rows != camera.height) {
    throw std::invalid_argument("Localize: the image must be 8-bit BGR of the camera's size " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                                ", got " + std::to_string(image_bgr.cols) + "x" +
                                std::to_string(image_bgr.rows) + " with " +
                                std::to_string(image_bgr.channels()) + " channels");
  }
  LocalizationResult result;
  result.cam_from_map = cam_from_map_prior;
  if (!IsFinite(cam_from_map_prior)) {
    result.status = LocalizationStatus::kBadPrior;
    result.reason = "the prior pose is not finite";
    return result;
  }
  torch::NoGradGuard no_grad;
  const torch::Device device(impl_->device);

  // The image once: at the network's scale and input size.
  auto t0 = std::chrono::steady_clock::now();
  PinholeCamera net_camera;
  const cv::Mat scaled = ResizeForNetwork(image_bgr, camera, o.resize_scale, &net_camera);
  net_camera.width = n.input_width;
  net_camera.height = n.input_height;
  const torch::Tensor rgb =
      ImageToChw(BgrToNetworkInput(scaled, n.input_width, n.input_height)).unsqueeze(0).to(device);
  DepthProjector projector(net_camera, o.projection);
  double image_s = SecondsSince(t0);

  std::vector<Eigen::Vector3f> points_in_cam;
  std::vector<uint32_t> map_ids;
  std::vector<Correspondence> correspondences;
  std::vector<torch::Tensor> image_features;
  size_t features_of = 0;  // the network whose image pyramid image_features holds

  // One pass from `from`: its PassResult (times included), the estimate it gives (`next`), and a
  // failure status and reason when no map projects near `from`.
  struct Pass {
    PassResult pr;
    Rigid3d next;
    bool covariance_valid = false;
    Matrix6d covariance = Matrix6d::Zero();
    LocalizationStatus failure = LocalizationStatus::kOk;
    std::string reason;
  };
  auto run_pass = [&](int pass, const Rigid3d& from) {
    Pass r;
    PassResult& pr = r.pr;
    // Pre-processing: the local map at the estimate, projected for the network.
    auto t0 = std::chrono::steady_clock::now();
    impl_->index->Crop(impl_->cam_from_velo.Inverse() * from, impl_->cam_from_velo, o.crop,
                       &points_in_cam, &map_ids);
    const DepthImage& depth = projector.Project(points_in_cam);
    pr.projected_points = static_cast<int>(depth.occupied.size());
    cv::Mat depth_input;
    depth.depth_m.convertTo(depth_input, CV_32F, 1.0 / 100.0);
    const torch::Tensor depth_tensor = ImageToChw(depth_input).unsqueeze(0).to(device);
    pr.times.preprocess_s = SecondsSince(t0);
    if (pr.projected_points < o.min_projected_points) {
      r.failure = LocalizationStatus::kNoMap;
      r.reason = "pass " + std::to_string(pass + 1) + ": only " +
                 std::to_string(pr.projected_points) +
                 " map points project into the image at the estimate (need " +
                 std::to_string(o.min_projected_points) + "): no map near this pose";
      pr.cam_from_map = pr.mlp_cam_from_map = r.next = from;
      return r;
    }

    // The network.
    t0 = std::chrono::steady_clock::now();
    const size_t which = impl_->net_of_pass[pass];
    PoseNet& net = impl_->nets[which];
    // The image's pyramid depends on the weights and the image only: computed again only when
    // this pass's network differs from the one that computed it (counted in that pass's time).
    if (image_features.empty() || which != features_of) {
      image_features = net->EncodeImage(rgb);
      features_of = which;
    }
    // A pass that takes the MLP pose skips the flow decoder.
    const bool solve = o.mode != "mlp" && pass + 1 >= std::min(o.first_solver_pass, o.passes);
    FlowRequest request;
    request.flow = solve;
    const std::vector<int>& reach = o.match_displacement;
    request.match_displacement = reach.empty() ? 0 : reach[reach.size() == 1 ? 0 : pass];
    request.from_coarse = pass < o.coarse_passes;
    const PoseNetOutput out = net->ForwardEncoded(image_features, depth_tensor, request);
    pr.mlp_cam_from_map = PredictedCorrection(out, 0) * from;
    torch::Tensor flow, heat;
    if (solve) {
      flow = out.flow_px[0].to(torch::kCPU).contiguous();  // [2, H, W]
      heat = out.heat[0][0].to(torch::kCPU).contiguous();  // [H, W]
    }
    pr.times.network_s = SecondsSince(t0);

    // Flow + heat -> correspondences, refined with the MLP pose as prior.
    t0 = std::chrono::steady_clock::now();
    r.next = pr.mlp_cam_from_map;
    if (solve) {
      const int64_t plane = static_cast<int64_t>(n.input_height) * n.input_width;
      FlowPlanes planes;
      planes.x = flow.data_ptr<float>();
      planes.y = planes.x + plane;
      planes.heat = o.use_heat ? heat.data_ptr<float>() : nullptr;
      planes.stride = n.input_width;
      FlowCorrespondences(depth, impl_->map.points, map_ids, planes, o.max_flow_px,
                          &correspondences);
      ThinOutEvenly(o.max_correspondences, &correspondences);
      PosePrior prior;
      Rigid3d x = from;
      if (o.mode == "hybrid") {
        prior.cam_from_map = pr.mlp_cam_from_map;
        prior.sqrt_information = PriorSigmas(o).cwiseInverse().asDiagonal();
        x = pr.mlp_cam_from_map;
      }
      // Only the last pass's covariance is reported: the others skip computing it.
      const bool want_covariance = o.refiner.compute_covariance && pass + 1 == o.passes;
      Matrix6d cov;
      const RefinementSummary s = RefinePose(o.refiner, net_camera, correspondences, prior, &x,
                                             want_covariance ? &cov : nullptr);
      pr.correspondences = s.num_correspondences;
      pr.inliers = s.num_inliers;
      // A solve that runs off (further than max_pass_step_m) where the MLP pose stays within
      // reach is dropped: the pass then takes the MLP pose, as a pass without a solve does.
      const bool solved = s.success && IsFinite(x);
      pr.solve_ran_off =
          solved && ComputePoseError(x, from).translation_m > o.max_pass_step_m &&
          ComputePoseError(pr.mlp_cam_from_map, from).translation_m <= o.max_pass_step_m;
      if (solved && !pr.solve_ran_off) {
        r.next = x;
        pr.solver_used = true;
        if (want_covariance) {
          r.covariance = cov;
          r.covariance_valid = true;
        }
      }
    }
    pr.times.solver_s = SecondsSince(t0);
    pr.cam_from_map = r.next;
    return r;
  };
  // The share of a solved pass's correspondences that agree with its solution (0 unsolved).
  auto inlier_ratio = [](const PassResult& pr) {
    return pr.solver_used ? static_cast<double>(pr.inliers) / std::max(1, pr.correspondences) : 0.0;
  };

  Rigid3d estimate = cam_from_map_prior;
  Rigid3d second_start;  // two_hypotheses: pass 1's MLP pose, beside its solve
  bool second_hypothesis = false;
  Matrix6d covariance = Matrix6d::Zero();
  bool covariance_valid = false;  // the last pass's solve's
  bool last_solved = false;
  int last_inliers = 0, last_correspondences = 0;
  for (int pass = 0; pass < o.passes; ++pass) {
    Pass p = run_pass(pass, estimate);
    if (pass == 0) p.pr.times.preprocess_s += image_s;
    if (second_hypothesis && p.failure == LocalizationStatus::kOk) {
      // The other start (pass 1's MLP pose) through the same pass; the one whose solve agrees
      // with more of its correspondences goes on. Both starts' time counts.
      Pass q = run_pass(pass, second_start);
      StageTimes both = p.pr.times;
      both.preprocess_s += q.pr.times.preprocess_s;
      both.network_s += q.pr.times.network_s;
      both.solver_s += q.pr.times.solver_s;
      const bool take_second =
          q.failure == LocalizationStatus::kOk && inlier_ratio(q.pr) > inlier_ratio(p.pr);
      if (take_second) {
        p = q;
        estimate = second_start;
      }
      p.pr.times = both;
      p.pr.hypotheses = 2;
      p.pr.took_mlp_hypothesis = take_second;
      second_hypothesis = false;
    }
    PassResult& pr = p.pr;
    result.times.preprocess_s += pr.times.preprocess_s;
    result.times.network_s += pr.times.network_s;
    result.times.solver_s += pr.times.solver_s;
    result.passes.push_back(pr);
    if (p.failure != LocalizationStatus::kOk) {
      result.status = p.failure;
      result.reason = p.reason;
      break;
    }
    last_solved = pr.solver_used;
    if (last_solved) {
      last_inliers = pr.inliers;
      last_correspondences = pr.correspondences;
    }
    if (p.covariance_valid) {
      covariance = p.covariance;
      covariance_valid = true;
    }
    const double step = ComputePoseError(p.next, estimate).translation_m;
    if (!IsFinite(p.next) || step > o.max_pass_step_m) {
      result.status = LocalizationStatus::kDiverged;
      result.reason = "pass " + std::to_string(pass + 1) + ": the estimate moved " +
                      std::to_string(step) + " m (max " + std::to_string(o.max_pass_step_m) +
                      "): diverged";
      break;
    }
    if (pass == 0 && o.two_hypotheses && pr.solver_used && o.passes > 1 &&
        ComputePoseError(pr.cam_from_map, pr.mlp_cam_from_map).translation_m >
            o.two_hypotheses_min_distance_m) {
      second_start = pr.mlp_cam_from_map;
      second_hypothesis = true;
    }
    estimate = p.next;
  }
  // Edge alignment refines a last solve that passed the inlier check: a flagged solve is not
  // within the few pixels the image's edges can pull from.
  const bool enough_inliers =
      last_inliers >= o.min_inlier_ratio * std::max(1, last_correspondences);
  if (result.reason.empty() && o.mode != "mlp" && last_solved && enough_inliers &&
      o.edge_alignment.enabled) {
    // The solve's pose aligned to the image's edges, with the map at full resolution.
    auto t0 = std::chrono::steady_clock::now();
    impl_->index->Crop(impl_->cam_from_velo.Inverse() * estimate, impl_->cam_from_velo, o.crop,
                       &points_in_cam, &map_ids);
    std::vector<Eigen::Vector3f> local_points;
    std::vector<float> local_intensity;
    local_points.reserve(map_ids.size());
    local_intensity.reserve(map_ids.size());
    const bool has_intensity = impl_->map.intensity.size() == impl_->map.points.size();
    for (uint32_t id : map_ids) {
      local_points.push_back(impl_->map.points[id]);
      local_intensity.push_back(has_intensity ? impl_->map.intensity[id] : 0.0f);
    }
    cv::Mat grey;
    cv::cvtColor(image_bgr, grey, cv::COLOR_BGR2GRAY);
    PassResult& last = result.passes.back();
    last.before_edge_alignment = estimate;
    const EdgeAlignSummary s =
        AlignToImageEdges(o.edge_alignment, camera, grey, local_points, local_intensity, &estimate,
                          covariance_valid ? &covariance : nullptr);
    last.edge_alignment_ran = true;
    last.edge_aligned = s.aligned;
    last.edge_points = s.num_points;
    last.cam_from_map = estimate;
    const double seconds = SecondsSince(t0);
    last.edge_alignment_s = seconds;
    last.times.solver_s += seconds;
    result.times.solver_s += seconds;
  }
  result.cam_from_map = estimate;
  if (!result.reason.empty()) return result;

  if (o.mode == "mlp" || !last_solved || !o.refiner.compute_covariance) {
    // No solve at the end: the prior's spread is what we know.
    covariance = PriorSigmas(o).cwiseAbs2().asDiagonal();
  }
  result.covariance = covariance;
  if (o.mode != "mlp" && !last_solved) {
    result.status = LocalizationStatus::kSolveFailed;
    result.reason = "the last pass's solve failed; the estimate is the network's pose alone";
    return result;
  }
  if (o.mode != "mlp" && !enough_inliers) {
    result.status = LocalizationStatus::kLowInliers;
    result.reason = "only " + std::to_string(last_inliers) + " of " +
                    std::to_string(last_correspondences) +
                    " correspondences agree with the final pose (localizer.min_inlier_ratio)";
    return result;
  }
  result.success = true;
  return result;
}

}  // namespace lhmap::nn
