#include "lhmap/nn/training_data.h"

#include <opencv2/imgproc.hpp>

#include "lhmap/core/config.h"
#include "lhmap/core/network_input.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/mapping/map_build.h"

namespace lhmap::nn {

void SampleOptions::Check() const {
  CheckInRange("input_height", input_height, 64, 4096);
  CheckInRange("input_width", input_width, 64, 8192);
  CheckInRange("resize_scale", resize_scale, 0.05, 4.0);
  CheckInRange("max_t_m", max_t_m, 0.0, 20.0);
  CheckInRange("max_r_deg", max_r_deg, 0.0, 90.0);
  CheckInRange("color_jitter", color_jitter, 0.0, 0.9);
  CheckInRange("flip_probability", flip_probability, 0.0, 1.0);
  if (noise_levels.size() % 2 != 0) {
    throw std::invalid_argument("noise_levels must hold pairs: [t1_m, r1_deg, t2_m, r2_deg, ...]");
  }
  for (double v : noise_levels) CheckInRange("noise_levels", v, 0.0, 90.0);
}

SequenceSamples::SequenceSamples(const std::string& root, const std::string& sequence,
                                 const std::string& map_pcd, const SampleOptions& options,
                                 const std::string& poses_path)
    : options_(options), sequence_(std::make_unique<KittiSequence>(root, sequence, poses_path)) {
  options_.Check();
  if (!sequence_->has_poses()) {
    throw std::invalid_argument("sequence " + sequence + " has no poses: it cannot be trained on");
  }
  map_ = std::make_unique<PointMap>(map_pcd.empty() ? BuildMap(*sequence_, MapBuildOptions(), false)
                                                    : ReadPcd(map_pcd));
  index_ = std::make_unique<MapIndex>(*map_);
}

void ComputeFlowTarget(const DepthImage& depth, const std::vector<Eigen::Vector3f>& points_in_init,
                       const Rigid3d& correction, cv::Mat* flow, cv::Mat* mask) {
  *flow = cv::Mat::zeros(depth.depth_m.size(), CV_32FC2);
  *mask = cv::Mat::zeros(depth.depth_m.size(), CV_32F);
  const Eigen::Matrix3f r = correction.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = correction.translation.cast<float>();
  for (const cv::Point& px : depth.occupied) {
    const Eigen::Vector3f p = r * points_in_init[depth.index.at<int32_t>(px)] + t;
    if (p.z() < 0.1f) continue;
    const Eigen::Vector2d target = depth.camera.Project(p.cast<double>());
    flow->at<cv::Vec2f>(px) =
        cv::Vec2f(static_cast<float>(target.x() - px.x), static_cast<float>(target.y() - px.y));
    mask->at<float>(px) = 1.0f;
  }
}

MappingSample SequenceSamples::BuildMapping(size_t frame, std::mt19937_64& rng) const {
  MappingSample m;
  m.base = Build(frame, rng, /*augment=*/false);
  const TrainingSample& s = m.base;
  const Rigid3d cam2_from_velo = sequence_->calibration().Cam2FromVelo();
  std::vector<Eigen::Vector3f> init_points;
  std::vector<uint32_t> map_ids;
  index_->Crop(cam2_from_velo.Inverse() * s.init_cam_from_map, cam2_from_velo, options_.crop,
               &init_points, &map_ids);
  std::vector<Eigen::Vector3f> gt_points(init_points.size());
  const Eigen::Matrix3f r = s.correction.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = s.correction.translation.cast<float>();
  for (size_t i = 0; i < init_points.size(); ++i) gt_points[i] = r * init_points[i] + t;
  const DepthImage init = ProjectPoints(init_points, s.camera, options_.projection);
  const DepthImage gt = ProjectPoints(gt_points, s.camera, options_.projection);
  gt.depth_m.convertTo(m.gt_depth, CV_32F, 1.0 / 100.0);
  m.both_visible = cv::Mat::zeros(gt.depth_m.size(), CV_32F);
  m.gt_to_init = cv::Mat::zeros(gt.depth_m.size(), CV_32FC2);
  m.gt_map_index = cv::Mat(gt.depth_m.size(), CV_32S, cv::Scalar(-1));
  for (const cv::Point& px : gt.occupied) {
    const int32_t i = gt.index.at<int32_t>(px);
    m.gt_map_index.at<int32_t>(px) = static_cast<int32_t>(map_ids[i]);
    const Eigen::Vector3f& p = init_points[i];
    const Eigen::Vector2d q = s.camera.Project(p.cast<double>());
    const cv::Point init_px(static_cast<int>(std::floor(q.x() + 0.5)),
                            static_cast<int>(std::floor(q.y() + 0.5)));
    if (init_px.x < 0 || init_px.y < 0 || init_px.x >= s.camera.width ||
        init_px.y >= s.camera.height || init.index.at<int32_t>(init_px) != i) {
      continue;
    }
    m.both_visible.at<float>(px) = 1.0f;
    m.gt_to_init.at<cv::Vec2f>(px) =
        cv::Vec2f(static_cast<float>(init_px.x), static_cast<float>(init_px.y));
  }
  return m;
}

TrainingSample SequenceSamples::Build(size_t frame, std::mt19937_64& rng, bool augment) const {
  const SampleOptions& o = options_;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  TrainingSample s;
  s.gt_cam_from_map = sequence_->Cam2FromMap(frame);
  double max_t = o.max_t_m, max_r = o.max_r_deg;
  if (!o.noise_levels.empty()) {
    const size_t level =
        std::uniform_int_distribution<size_t>(0, o.noise_levels.size() / 2 - 1)(rng);
    max_t = o.noise_levels[2 * level];
    max_r = o.noise_levels[2 * level + 1];
  }
  const Rigid3d delta = SamplePerturbation(rng, max_t, max_r);
  s.init_cam_from_map = delta * s.gt_cam_from_map;
  s.correction = delta.Inverse();

  // Image: resized (intrinsics with it), then optionally mirrored.
  PinholeCamera camera;
  cv::Mat image =
      ResizeForNetwork(sequence_->ReadImage(frame), sequence_->camera2(), o.resize_scale, &camera);
  const bool flip = augment && u01(rng) < o.flip_probability;
  // The network sees the image bottom/right padded or cropped to its input size; K is unchanged.
  camera.width = o.input_width;
  camera.height = o.input_height;
  if (flip) {
    cv::flip(image, image, 1);
    camera.cx = (image.cols - 1) - camera.cx;  // mirrored about the image's own centre
  }
  s.camera = camera;

  // Local map at the perturbed pose, in its camera frame (mirrored with the image).
  const Rigid3d cam2_from_velo = sequence_->calibration().Cam2FromVelo();
  std::vector<Eigen::Vector3f> points;
  index_->Crop(cam2_from_velo.Inverse() * s.init_cam_from_map, cam2_from_velo, o.crop, &points,
               nullptr);
  Rigid3d correction = s.correction;
  if (flip) {
    for (auto& p : points) p.x() = -p.x();
    // M correction M with M = diag(-1, 1, 1): the same motion seen in the mirror.
    const Eigen::Matrix3d m = Eigen::Vector3d(-1, 1, 1).asDiagonal();
    correction = Rigid3d(Eigen::Quaterniond(m * correction.rotation.toRotationMatrix() * m),
                         m * correction.translation);
  }
  s.correction = correction;
  const DepthImage depth = ProjectPoints(points, camera, o.projection);
  depth.depth_m.convertTo(s.depth, CV_32F, 1.0 / 100.0);
  ComputeFlowTarget(depth, points, correction, &s.flow, &s.flow_mask);

  // Colour jitter, RGB order, ImageNet normalisation, then the zero padding (as the authors do).
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, 1.0 / 255.0);
  if (augment && o.color_jitter > 0.0) {
    std::uniform_real_distribution<double> j(1.0 - o.color_jitter, 1.0 + o.color_jitter);
    const double brightness = j(rng), contrast = j(rng), saturation = j(rng);
    rgb *= brightness;
    const cv::Scalar mean = cv::mean(rgb);
    const double grey_mean = (mean[0] + mean[1] + mean[2]) / 3.0;
    rgb = (rgb - cv::Scalar::all(grey_mean)) * contrast + cv::Scalar::all(grey_mean);
    cv::Mat grey;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    cv::cvtColor(grey, grey, cv::COLOR_GRAY2RGB);
    rgb = grey + (rgb - grey) * saturation;
    cv::min(cv::max(rgb, 0.0), 1.0, rgb);
  }
  s.rgb = NormalizeForNetwork(rgb, o.input_width, o.input_height);
  return s;
}

}  // namespace lhmap::nn
