#include "lhmap/pipeline/localizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>

#include "lhmap/core/config.h"
#include "lhmap/core/network_input.h"

namespace lhmap::pipeline {
namespace {

// The MLP prior's standard deviations in the tangent order [rotation (rad), translation (m)].
Vector6d PriorSigmas(const LocalizerOptions& o) {
  const double r = o.prior_sigma_r_deg * M_PI / 180.0, t = o.prior_sigma_t_m;
  return (Vector6d() << r, r, r, t, t, t).finished();
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The share of a solved pass's correspondences that agree with its solution (0 unsolved).
double InlierRatio(const PassResult& pr) {
  return pr.solver_used ? static_cast<double>(pr.inliers) / std::max(1, pr.correspondences) : 0.0;
}

// ForwardShift(d) * cam_from_map: the camera advanced by d metres along its own forward axis (z),
// so that every map point lies d nearer along it.
Rigid3d ForwardShift(double metres) {
  return Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, -metres));
}

// `pose`'s orientation with its camera centre at `centre` (map frame).
Rigid3d WithCentre(const Rigid3d& pose, const Eigen::Vector3d& centre) {
  return Rigid3d(pose.rotation, -(pose.rotation * centre));
}

// The pose share_t of the way from `from`'s camera centre to `to`'s and share_r of the way
// (slerp) from its orientation to `to`'s; `from` itself, bit for bit, when both shares are 0.
Rigid3d TowardsPose(const Rigid3d& from, const Rigid3d& to, double share_t, double share_r) {
  if (share_t == 0.0 && share_r == 0.0) return from;
  const Eigen::Vector3d centre_from = from.Inverse().translation;
  const Eigen::Vector3d centre_to = to.Inverse().translation;
  const Eigen::Vector3d centre = centre_from + share_t * (centre_to - centre_from);
  const Eigen::Quaterniond rotation = from.rotation.slerp(share_r, to.rotation).normalized();
  return Rigid3d(rotation, -(rotation * centre));
}

// The move of `to`'s camera centre from `from`'s (map frame), split along `from`'s forward
// (optical) axis and across it.
struct CentreMove {
  Eigen::Vector3d along, across;
};
CentreMove CentreMoveOf(const Rigid3d& from, const Rigid3d& to) {
  const Eigen::Vector3d forward = from.rotation.inverse() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d move = to.Inverse().translation - from.Inverse().translation;
  const Eigen::Vector3d along = move.dot(forward) * forward;
  return {along, move - along};
}

// `solved` with its camera centre's move from `from`'s along `from`'s forward axis scaled by
// `share` (1: the solve as it is; 0: `from`'s position along that axis); its orientation and its
// move across the axis kept.
Rigid3d WithForwardShare(const Rigid3d& from, const Rigid3d& solved, double share) {
  if (share == 1.0) return solved;
  const CentreMove move = CentreMoveOf(from, solved);
  return WithCentre(solved, from.Inverse().translation + share * move.along + move.across);
}

// The covariance of WithForwardShare(from, solved, share, ...) from `cov`, the solve's (in the
// tangent of docs/conventions.md): along `from`'s forward axis the estimate keeps 1 - share of
// `from`'s position, whose spread is `from_sigma_m`, instead of the solve's. The tangent's
// translation is a shift in camera coordinates (the centre moves by -R^T dt; a rotation about
// the centre leaves it), so that axis is g = R f there, and the shift's map is
// I - (1 - share) g g^T.
Matrix6d CovarianceWithForwardShare(const Rigid3d& from, const Rigid3d& solved, double share,
                                    double from_sigma_m, const Matrix6d& cov) {
  if (share == 1.0) return cov;
  const Eigen::Vector3d g = solved.rotation * (from.rotation.inverse() * Eigen::Vector3d::UnitZ());
  const Eigen::Matrix3d gg = g * g.transpose();
  Matrix6d a = Matrix6d::Identity();
  a.block<3, 3>(3, 3) -= (1.0 - share) * gg;
  Matrix6d out = a * cov * a.transpose();
  const double kept_sigma_m = (1.0 - share) * from_sigma_m;
  out.block<3, 3>(3, 3) += kept_sigma_m * kept_sigma_m * gg;
  return 0.5 * (out + out.transpose());
}

// `pose` moved by `share` of `solved`'s move from `from` across `from`'s forward axis (nothing
// along it); its orientation unchanged.
Rigid3d MovedAcross(const Rigid3d& pose, const Rigid3d& from, const Rigid3d& solved, double share) {
  return WithCentre(pose, pose.Inverse().translation + share * CentreMoveOf(from, solved).across);
}

// Whether a held pass moves its start towards its MLP pose (localizer.held_pass_mlp_share_t / _r).
bool BlendsHeldPasses(const LocalizerOptions& o) {
  return o.held_pass_mlp_share_t > 0.0 || o.held_pass_mlp_share_r > 0.0;
}

// What a held pass did with its pose, for the status reason.
const char* HeldPassOutcome(const LocalizerOptions& o) {
  if (o.held_pass_takes_mlp) return "took its MLP pose (localizer.held_pass_takes_mlp)";
  const bool across = o.held_pass_solve_share_across > 0.0;
  if (BlendsHeldPasses(o)) {
    return across ? "moved its start towards its MLP pose and part of its solve's way across the "
                    "forward axis (localizer.held_pass_mlp_share_t / _r, "
                    "held_pass_solve_share_across)"
                  : "moved its start towards its MLP pose (localizer.held_pass_mlp_share_t / _r)";
  }
  if (across) {
    return "moved its start part of its solve's way across the forward axis "
           "(localizer.held_pass_solve_share_across)";
  }
  return "kept its start (localizer.hold_low_inlier_passes)";
}

}  // namespace

void LocalizerOptions::Check() const {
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
  CheckInRange("localizer.unrefined_passes", unrefined_passes, 0, passes);
  CheckInRange("localizer.two_hypotheses_min_distance_m", two_hypotheses_min_distance_m, 0.0, 1e4);
  CheckInRange("localizer.resize_scale", resize_scale, 0.05, 4.0);
  CheckInRange("localizer.prior_sigma_t_m", prior_sigma_t_m, 1e-4, 100.0);
  CheckInRange("localizer.prior_sigma_r_deg", prior_sigma_r_deg, 1e-3, 180.0);
  CheckInRange("localizer.covariance_scale", covariance_scale, 1e-6, 1e8);
  CheckInRange("localizer.max_flow_px", max_flow_px, 0.1, 1e4);
  CheckInRange("localizer.max_correspondences", max_correspondences, 0, 100000000);
  CheckInRange("localizer.min_projected_points", min_projected_points, 6, 100000000);
  CheckInRange("localizer.max_pass_step_m", max_pass_step_m, 0.01, 1e4);
  CheckInRange("localizer.min_inlier_ratio", min_inlier_ratio, 0.0, 1.0);
  CheckInRange("localizer.held_pass_mlp_share_t", held_pass_mlp_share_t, 0.0, 1.0);
  CheckInRange("localizer.held_pass_mlp_share_r", held_pass_mlp_share_r, 0.0, 1.0);
  if (held_pass_takes_mlp && BlendsHeldPasses(*this)) {
    throw std::invalid_argument(
        "localizer.held_pass_mlp_share_t / _r blend a held pass's start with its MLP pose; with "
        "localizer.held_pass_takes_mlp the pass takes the MLP pose whole: set one or the other");
  }
  CheckInRange("localizer.solve_forward_share", solve_forward_share, 0.0, 1.0);
  CheckInRange("localizer.held_pass_solve_share_across", held_pass_solve_share_across, 0.0, 1.0);
  if (held_pass_takes_mlp && held_pass_solve_share_across > 0.0) {
    throw std::invalid_argument(
        "localizer.held_pass_solve_share_across moves a held pass's start by part of its solve; "
        "with localizer.held_pass_takes_mlp a held pass takes its MLP pose instead: set one");
  }
  CheckInRange("localizer.flag_max_distance_from_prior_m", flag_max_distance_from_prior_m, 0.0,
               1e4);
  crop.Check();
  projection.Check();
  refiner.Check();
  edge_alignment.Check();
  forward_search.Check();
  ground.Check();
  if (forward_search.before_pass > passes) {
    throw std::invalid_argument(
        "forward_search.before_pass (" + std::to_string(forward_search.before_pass) +
        ") must not exceed localizer.passes (" + std::to_string(passes) + ")");
  }
}

// One Localize call's state: the image at the network's scale, its camera and projector, and the
// buffers every pass reuses.
struct Localizer::Frame {
  PinholeCamera net_camera;  // intrinsics at the network's scale, of the network's input size
  std::unique_ptr<DepthProjector> projector;
  double image_s = 0.0;  // preparing the image (counted in pass 1's pre-processing)
  std::vector<Eigen::Vector3f> points_in_cam;
  std::vector<uint32_t> map_ids;
  std::vector<Correspondence> correspondences;
};

// One pass from one start: its PassResult (times included), the estimate it gives (`next`), and a
// failure status and reason when no map projects near the start.
struct Localizer::PassOutcome {
  PassResult pr;
  Rigid3d next;
  bool covariance_valid = false;
  Matrix6d covariance = Matrix6d::Zero();
  LocalizationStatus failure = LocalizationStatus::kOk;
  std::string reason;
};

// What the passes leave behind: whether the last accepted pass solved, its inlier count, and the
// last solve's covariance.
struct Localizer::LastSolve {
  bool solved = false;
  int inliers = 0, correspondences = 0;  // of the last pass that solved
  bool covariance_valid = false;
  Matrix6d covariance = Matrix6d::Zero();
  bool EnoughInliers(double min_ratio) const {
    return inliers >= min_ratio * std::max(1, correspondences);
  }
};

Localizer::Localizer(const LocalizerOptions& options, const PoseNetworkSource& networks,
                     PointMap map, const Rigid3d& cam_from_velo)
    : options_(options), map_(std::move(map)), cam_from_velo_(cam_from_velo) {
  options_.Check();
  if (options_.coarse_passes > 0 && !networks.info.has_coarse_level) {
    throw std::invalid_argument(
        "localizer.coarse_passes needs a network with a coarse matching level "
        "(network.flow_decoder match and network.match_coarse_displacement > 0)");
  }
  // A checkpoint named for several passes is loaded once and shared by them.
  std::vector<std::string> loaded;
  for (int pass = 0; pass < options_.passes; ++pass) {
    const std::string& path = options_.models[options_.models.size() == 1 ? 0 : pass];
    const auto it = std::find(loaded.begin(), loaded.end(), path);
    if (it != loaded.end()) {
      network_of_pass_.push_back(static_cast<size_t>(it - loaded.begin()));
      continue;
    }
    network_of_pass_.push_back(networks_.size());
    networks_.push_back(networks.load(path));
    loaded.push_back(path);
  }
  index_ = std::make_unique<MapIndex>(map_);
  ground_crop_ = GroundCrop(options_.ground, cam_from_velo_);
}

Localizer::~Localizer() = default;

void Localizer::SetEdgeMap(PointMap edge_map) {
  if (edge_map.size() == 0) {
    throw std::invalid_argument("Localizer::SetEdgeMap: the edge map holds no points");
  }
  edge_map_ = std::move(edge_map);
  edge_index_ = std::make_unique<MapIndex>(edge_map_);
}

LocalizationResult Localizer::Localize(const cv::Mat& image_bgr, const PinholeCamera& camera,
                                       const Rigid3d& cam_from_map_prior) {
  // Check the input: a wrong image is an error, a non-finite prior a result.
  CheckImage(image_bgr, camera);
  LocalizationResult result;
  result.cam_from_map = cam_from_map_prior;
  if (!IsFinite(cam_from_map_prior)) {
    result.status = LocalizationStatus::kBadPrior;
    result.reason = "the prior pose is not finite";
    return result;
  }
  // Prepare the frame: the image once, at the network's scale and input size.
  Frame frame;
  PrepareFrame(image_bgr, camera, &frame);

  // The passes (docs/localizer.md): each projects the map at the estimate, runs the network and
  // solves the flow's correspondences with the MLP pose as prior.
  Rigid3d estimate = cam_from_map_prior;
  std::optional<Rigid3d> second_start;  // two_hypotheses: pass 1's MLP pose, beside its solve
  LastSolve last;
  for (int pass = 0; pass < options_.passes; ++pass) {
    // forward_search.before_pass (ceres / hybrid): this pass starts from the estimate moved along
    // the camera's forward axis.
    StageTimes search_times;
    double shift_m = 0.0;
    const bool search =
        options_.mode != LocalizerMode::kMlp && pass + 1 == options_.forward_search.before_pass;
    std::optional<PoseNetworkOutput> picked;  // the network's output at the search's pick
    if (search) {
      estimate = SearchForward(pass, estimate, &frame, &shift_m, &search_times, &picked);
    }
    PassOutcome outcome = RunPass(pass, estimate, &frame, picked ? &*picked : nullptr);
    if (pass == 0) outcome.pr.times.preprocess_s += frame.image_s;
    outcome.pr.times += search_times;
    // Choose between two starts: pass 1's solve and its MLP pose (localizer.two_hypotheses).
    if (second_start && outcome.failure == LocalizationStatus::kOk) {
      outcome = ChooseBetweenStarts(pass, std::move(outcome), *second_start, &frame, &estimate);
    }
    outcome.pr.forward_searched = search;
    outcome.pr.forward_shift_m = shift_m;
    outcome.pr.forward_at_end = search && AtEndOfScan(options_.forward_search, shift_m);
    second_start.reset();
    // Accept the pass, or stop: no map near the estimate, or a step beyond max_pass_step_m.
    if (!AcceptPass(pass, outcome, estimate, &last, &result)) break;
    if (WantsSecondStart(pass, outcome.pr)) second_start = outcome.pr.mlp_cam_from_map;
    estimate = outcome.next;
    // ground.after_every_pass: the next pass starts from the estimate snapped to the road.
    if (options_.ground.enabled && options_.ground.after_every_pass && pass + 1 < options_.passes) {
      SnapToRoad(&frame, &estimate, &result.passes.back(), &result);
    }
  }
  // Align to the image's edges: a last solve that passed the inlier check, at full resolution.
  if (result.reason.empty() && options_.mode != LocalizerMode::kMlp && last.solved &&
      last.EnoughInliers(options_.min_inlier_ratio) && options_.edge_alignment.enabled) {
    AlignToEdges(image_bgr, camera, last, &frame, &estimate, &result);
  }
  // The ground: the final estimate snapped to the road below it.
  if (result.reason.empty() && options_.ground.enabled) {
    SnapToRoad(&frame, &estimate, &result.passes.back(), &result);
  }
  // Finish: the covariance, the status and the success flag.
  Finish(estimate, cam_from_map_prior, last, &result);
  return result;
}

void Localizer::CheckImage(const cv::Mat& image_bgr, const PinholeCamera& camera) {
  if (image_bgr.type() != CV_8UC3 || image_bgr.cols != camera.width ||
      image_bgr.rows != camera.height) {
    throw std::invalid_argument("Localize: the image must be 8-bit BGR of the camera's size " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                                ", got " + std::to_string(image_bgr.cols) + "x" +
                                std::to_string(image_bgr.rows) + " with " +
                                std::to_string(image_bgr.channels()) + " channels");
  }
}

void Localizer::PrepareFrame(const cv::Mat& image_bgr, const PinholeCamera& camera, Frame* frame) {
  const auto t0 = std::chrono::steady_clock::now();
  const PoseNetworkInfo info = networks_.front()->info();
  const cv::Mat scaled =
      ResizeForNetwork(image_bgr, camera, options_.resize_scale, &frame->net_camera);
  frame->net_camera.width = info.input_width;
  frame->net_camera.height = info.input_height;
  const cv::Mat input = BgrToNetworkInput(scaled, info.input_width, info.input_height);
  for (const auto& network : networks_) network->SetImage(input);
  frame->projector = std::make_unique<DepthProjector>(frame->net_camera, options_.projection);
  frame->image_s = SecondsSince(t0);
}

const DepthImage& Localizer::ProjectAt(const Rigid3d& cam_from_map, Frame* frame,
                                       cv::Mat* depth_input) const {
  index_->Crop(cam_from_velo_.Inverse() * cam_from_map, cam_from_velo_, options_.crop,
               &frame->points_in_cam, &frame->map_ids);
  const DepthImage& depth = frame->projector->Project(frame->points_in_cam);
  depth.depth_m.convertTo(*depth_input, CV_32F, 1.0 / 100.0);
  return depth;
}

PoseQuery Localizer::QueryOfPass(int pass) const {
  PoseQuery query;
  query.flow = options_.mode != LocalizerMode::kMlp &&
               pass + 1 >= std::min(options_.first_solver_pass, options_.passes);
  const std::vector<int>& reach = options_.match_displacement;
  query.match_displacement = reach.empty() ? 0 : reach[reach.size() == 1 ? 0 : pass];
  query.from_coarse = pass < options_.coarse_passes;
  query.fine_level = pass >= options_.unrefined_passes;
  return query;
}

Rigid3d Localizer::SearchForward(int pass, const Rigid3d& from, Frame* frame, double* shift_m,
                                 StageTimes* times, std::optional<PoseNetworkOutput>* picked) {
  // The network's flow from each start of the scan, as the pass would query it; its median length
  // over the projected pixels is the start's score (a start with too few of them has none). Where
  // the pass queries the flow itself, each start's output is kept for the pass to reuse.
  const std::vector<double> offsets = ForwardSearchOffsets(options_.forward_search);
  PoseQuery query = QueryOfPass(pass);
  const bool reusable = query.flow;
  query.flow = true;
  std::vector<double> scores(offsets.size(), std::numeric_limits<double>::infinity());
  std::vector<std::optional<PoseNetworkOutput>> outputs(offsets.size());
  for (size_t k = 0; k < offsets.size(); ++k) {
    auto t0 = std::chrono::steady_clock::now();
    const Rigid3d start = ForwardShift(offsets[k]) * from;
    cv::Mat depth_input;
    const DepthImage& depth = ProjectAt(start, frame, &depth_input);
    times->preprocess_s += SecondsSince(t0);
    if (static_cast<int>(depth.occupied.size()) < options_.min_projected_points) continue;
    t0 = std::chrono::steady_clock::now();
    PoseNetworkOutput out = networks_[network_of_pass_[pass]]->Run(depth_input, query);
    times->network_s += SecondsSince(t0);
    scores[k] = MedianFlowLength(out.flow_x_px, out.flow_y_px, depth.occupied);
    if (reusable) outputs[k] = std::move(out);
  }
  // The lowest smoothed score; none finite (no map near any start): the estimate stays.
  const int centre = static_cast<int>(offsets.size() / 2);
  const int best = SmoothedArgmin(scores, options_.forward_search.smoothing, centre);
  *shift_m = best < 0 ? 0.0 : offsets[best];
  if (best >= 0) *picked = std::move(outputs[best]);
  return ForwardShift(*shift_m) * from;
}

Localizer::PassOutcome Localizer::RunPass(int pass, const Rigid3d& from, Frame* frame,
                                          const PoseNetworkOutput* ran) {
  PassOutcome r;
  PassResult& pr = r.pr;
  // Pre-processing: the local map at the estimate, projected for the network.
  auto t0 = std::chrono::steady_clock::now();
  cv::Mat depth_input;
  const DepthImage& depth = ProjectAt(from, frame, &depth_input);
  pr.projected_points = static_cast<int>(depth.occupied.size());
  pr.times.preprocess_s = SecondsSince(t0);
  if (pr.projected_points < options_.min_projected_points) {
    r.failure = LocalizationStatus::kNoMap;
    r.reason = "pass " + std::to_string(pass + 1) + ": only " +
               std::to_string(pr.projected_points) +
               " map points project into the image at the estimate (need " +
               std::to_string(options_.min_projected_points) + "): no map near this pose";
    pr.cam_from_map = pr.mlp_cam_from_map = r.next = from;
    return r;
  }

  // The network (unless it already ran here). A pass that takes the MLP pose skips the flow.
  t0 = std::chrono::steady_clock::now();
  const PoseQuery query = QueryOfPass(pass);
  const PoseNetworkOutput out =
      ran != nullptr ? *ran : networks_[network_of_pass_[pass]]->Run(depth_input, query);
  pr.mlp_cam_from_map = out.correction * from;
  pr.times.network_s = SecondsSince(t0);

  // Flow + heat -> correspondences, refined with the MLP pose as prior.
  t0 = std::chrono::steady_clock::now();
  r.next = pr.mlp_cam_from_map;
  if (query.flow) SolvePass(pass, from, depth, out, frame, &r);
  pr.times.solver_s = SecondsSince(t0);
  pr.cam_from_map = r.next;
  return r;
}

void Localizer::SolvePass(int pass, const Rigid3d& from, const DepthImage& depth,
                          const PoseNetworkOutput& out, Frame* frame, PassOutcome* outcome) const {
  PassResult& pr = outcome->pr;
  FlowPlanes planes;
  planes.x = out.flow_x_px.ptr<float>();
  planes.y = out.flow_y_px.ptr<float>();
  planes.heat = options_.use_heat ? out.heat.ptr<float>() : nullptr;
  planes.stride = out.flow_x_px.cols;
  FlowCorrespondences(depth, map_.points, frame->map_ids, planes, options_.max_flow_px,
                      &frame->correspondences, options_.max_correspondences);
  PosePrior prior;
  Rigid3d x = from;
  if (options_.mode == LocalizerMode::kHybrid) {
    prior.cam_from_map = pr.mlp_cam_from_map;
    prior.sqrt_information = PriorSigmas(options_).cwiseInverse().asDiagonal();
    x = pr.mlp_cam_from_map;
  }
  // Only the last pass's covariance is reported: the others skip computing it.
  const bool want_covariance = options_.refiner.compute_covariance && pass + 1 == options_.passes;
  Matrix6d cov;
  const RefinementSummary s =
      RefinePose(options_.refiner, frame->net_camera, frame->correspondences, prior, &x,
                 want_covariance ? &cov : nullptr);
  pr.correspondences = s.num_correspondences;
  pr.inliers = s.num_inliers;
  // A solve that runs off (further than max_pass_step_m) where the MLP pose stays within reach is
  // dropped: the pass then takes the MLP pose, as a pass without a solve does.
  const bool solved = s.success && IsFinite(x);
  pr.solve_ran_off =
      solved && ComputePoseError(x, from).translation_m > options_.max_pass_step_m &&
      ComputePoseError(pr.mlp_cam_from_map, from).translation_m <= options_.max_pass_step_m;
  if (solved && !pr.solve_ran_off) {
    outcome->next = WithForwardShare(from, x, options_.solve_forward_share);
    pr.solver_used = true;
    if (want_covariance) {
      outcome->covariance =
          CovarianceWithForwardShare(from, x, options_.solve_forward_share,
                                     options_.prior_sigma_t_m, options_.covariance_scale * cov);
      outcome->covariance_valid = true;
    }
    // A solve that too few of its correspondences agree with: the pass keeps its start (or
    // takes its MLP pose).
    pr.held = options_.hold_low_inlier_passes &&
              pr.inliers < options_.min_inlier_ratio * std::max(1, pr.correspondences);
    if (pr.held) {
      outcome->next = options_.held_pass_takes_mlp
                          ? pr.mlp_cam_from_map
                          : TowardsPose(from, pr.mlp_cam_from_map, options_.held_pass_mlp_share_t,
                                        options_.held_pass_mlp_share_r);
      if (options_.held_pass_solve_share_across > 0.0) {
        outcome->next = MovedAcross(outcome->next, from, x, options_.held_pass_solve_share_across);
      }
      outcome->covariance_valid = false;  // the solve's, not the start's
    }
  }
}

Localizer::PassOutcome Localizer::ChooseBetweenStarts(int pass, PassOutcome from_solve,
                                                      const Rigid3d& mlp_start, Frame* frame,
                                                      Rigid3d* estimate) {
  // The other start (the previous pass's MLP pose) through the same pass; the one whose solve
  // agrees with more of its correspondences goes on. Both starts' time counts.
  PassOutcome from_mlp = RunPass(pass, mlp_start, frame);
  StageTimes both = from_solve.pr.times;
  both += from_mlp.pr.times;
  const bool take_mlp = from_mlp.failure == LocalizationStatus::kOk &&
                        InlierRatio(from_mlp.pr) > InlierRatio(from_solve.pr);
  PassOutcome kept = take_mlp ? std::move(from_mlp) : std::move(from_solve);
  if (take_mlp) *estimate = mlp_start;
  kept.pr.times = both;
  kept.pr.hypotheses = 2;
  kept.pr.took_mlp_hypothesis = take_mlp;
  return kept;
}

bool Localizer::AcceptPass(int pass, const PassOutcome& outcome, const Rigid3d& estimate,
                           LastSolve* last, LocalizationResult* result) const {
  const PassResult& pr = outcome.pr;
  result->times += pr.times;
  result->passes.push_back(pr);
  if (outcome.failure != LocalizationStatus::kOk) {
    result->status = outcome.failure;
    result->reason = outcome.reason;
    return false;
  }
  last->solved = pr.solver_used;
  if (last->solved) {
    last->inliers = pr.inliers;
    last->correspondences = pr.correspondences;
  }
  if (outcome.covariance_valid) {
    last->covariance = outcome.covariance;
    last->covariance_valid = true;
  }
  const double step = ComputePoseError(outcome.next, estimate).translation_m;
  if (!IsFinite(outcome.next) || step > options_.max_pass_step_m) {
    result->status = LocalizationStatus::kDiverged;
    result->reason = "pass " + std::to_string(pass + 1) + ": the estimate moved " +
                     std::to_string(step) + " m (max " + std::to_string(options_.max_pass_step_m) +
                     "): diverged";
    return false;
  }
  return true;
}

bool Localizer::WantsSecondStart(int pass, const PassResult& pr) const {
  return pass == 0 && options_.two_hypotheses && pr.solver_used && !pr.held &&
         options_.passes > 1 &&
         ComputePoseError(pr.cam_from_map, pr.mlp_cam_from_map).translation_m >
             options_.two_hypotheses_min_distance_m;
}

void Localizer::AlignToEdges(const cv::Mat& image_bgr, const PinholeCamera& camera,
                             const LastSolve& last, Frame* frame, Rigid3d* estimate,
                             LocalizationResult* result) const {
  const auto t0 = std::chrono::steady_clock::now();
  // The map (or its edge layer) around the solve's pose, at full resolution, with its LiDAR
  // intensity.
  const bool layer = edge_index_ != nullptr;
  const PointMap& edges = layer ? edge_map_ : map_;
  const MapIndex& index = layer ? *edge_index_ : *index_;
  index.Crop(cam_from_velo_.Inverse() * *estimate, cam_from_velo_, options_.crop,
             &frame->points_in_cam, &frame->map_ids);
  std::vector<Eigen::Vector3f> local_points;
  std::vector<float> local_intensity;
  local_points.reserve(frame->map_ids.size());
  local_intensity.reserve(frame->map_ids.size());
  const bool has_intensity = edges.intensity.size() == edges.points.size();
  for (uint32_t id : frame->map_ids) {
    local_points.push_back(edges.points[id]);
    local_intensity.push_back(has_intensity ? edges.intensity[id] : 0.0f);
  }
  cv::Mat grey;
  cv::cvtColor(image_bgr, grey, cv::COLOR_BGR2GRAY);
  PassResult& pass = result->passes.back();
  pass.before_edge_alignment = *estimate;
  const EdgeAlignSummary s =
      AlignToImageEdges(options_.edge_alignment, camera, grey, local_points, local_intensity,
                        estimate, last.covariance_valid ? &last.covariance : nullptr);
  pass.edge_alignment_ran = true;
  pass.edge_aligned = s.aligned;
  pass.edge_points = s.num_points;
  pass.cam_from_map = *estimate;
  const double seconds = SecondsSince(t0);
  pass.edge_alignment_s = seconds;
  pass.times.solver_s += seconds;
  result->times.solver_s += seconds;
}

void Localizer::SnapToRoad(Frame* frame, Rigid3d* estimate, PassResult* pass,
                           LocalizationResult* result) const {
  const auto t0 = std::chrono::steady_clock::now();
  index_->Crop(cam_from_velo_.Inverse() * *estimate, cam_from_velo_, ground_crop_,
               &frame->points_in_cam, nullptr);
  const std::optional<GroundPlane> plane = FitGroundPlane(options_.ground, frame->points_in_cam);
  pass->ground_ran = true;
  pass->ground_snapped = plane.has_value();
  pass->ground_inliers = plane ? plane->inliers : 0;
  pass->before_ground = *estimate;
  // A pass that took its solve carries the image's tilt; a held pass, or one without a solve,
  // the network's pose or its start.
  const TiltSource tilt = pass->solver_used && !pass->held ? TiltSource::kSolve : TiltSource::kNone;
  if (plane) *estimate = SnapToGround(options_.ground, *plane, *estimate, tilt);
  pass->cam_from_map = *estimate;
  const double seconds = SecondsSince(t0);
  pass->times.solver_s += seconds;
  result->times.solver_s += seconds;
}

void Localizer::Finish(const Rigid3d& estimate, const Rigid3d& prior, const LastSolve& last,
                       LocalizationResult* result) const {
  result->cam_from_map = estimate;
  if (!result->reason.empty()) return;  // stopped: no covariance
  const bool mlp = options_.mode == LocalizerMode::kMlp;
  // No solve at the end: the prior's spread is what we know.
  const bool held = !result->passes.empty() && result->passes.back().held;
  result->covariance = mlp || !last.solved || !options_.refiner.compute_covariance || held
                           ? Matrix6d(PriorSigmas(options_).cwiseAbs2().asDiagonal())
                           : last.covariance;
  if (!result->passes.empty() && result->passes.back().ground_snapped) {
    result->covariance = AddGroundInformation(options_.ground, result->covariance);
  }
  if (!mlp && !last.solved) {
    result->status = LocalizationStatus::kSolveFailed;
    result->reason = "the last pass's solve failed; the estimate is the network's pose alone";
    return;
  }
  if (!mlp && !last.EnoughInliers(options_.min_inlier_ratio)) {
    result->status = LocalizationStatus::kLowInliers;
    result->reason = "only " + std::to_string(last.inliers) + " of " +
                     std::to_string(last.correspondences) +
                     (held ? std::string(" correspondences agree with the last pass's solve; "
                                         "the pass ") +
                                 HeldPassOutcome(options_)
                           : std::string(" correspondences agree with the final pose "
                                         "(localizer.min_inlier_ratio)"));
    return;
  }
  const auto at_end = std::find_if(result->passes.begin(), result->passes.end(),
                                   [](const PassResult& p) { return p.forward_at_end; });
  if (options_.forward_search.unflag_at_range_end && at_end != result->passes.end()) {
    result->status = LocalizationStatus::kForwardSearchAtEnd;
    char reason[200];
    std::snprintf(reason, sizeof(reason),
                  "the forward search before pass %d found the shortest flow at the end of its "
                  "range (%+.2f m), so the estimate may lie beyond it "
                  "(forward_search.unflag_at_range_end)",
                  static_cast<int>(at_end - result->passes.begin()) + 1, at_end->forward_shift_m);
    result->reason = reason;
    return;
  }
  const double max_from_prior_m = options_.flag_max_distance_from_prior_m;
  if (max_from_prior_m > 0.0) {
    const double from_prior_m = ComputePoseError(estimate, prior).translation_m;
    if (from_prior_m > max_from_prior_m) {
      result->status = LocalizationStatus::kFarFromPrior;
      char reason[160];
      std::snprintf(reason, sizeof(reason),
                    "the estimate lies %.2f m from the prior, beyond "
                    "localizer.flag_max_distance_from_prior_m (%.2f m)",
                    from_prior_m, max_from_prior_m);
      result->reason = reason;
      return;
    }
  }
  result->success = true;
}

}  // namespace lhmap::pipeline
