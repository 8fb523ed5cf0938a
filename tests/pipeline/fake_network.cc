#include "fake_network.h"

#include <cmath>
#include <stdexcept>

namespace lhmap::test {
namespace {

struct Shared {
  PinholeCamera camera;
  std::vector<ScriptedStep> script;
  std::shared_ptr<FakeNetworkLog> log;
  PoseNetworkInfo info;
};

class FakeNetwork : public PoseNetwork {
 public:
  FakeNetwork(std::shared_ptr<const Shared> shared, int id) : shared_(std::move(shared)), id_(id) {}
  PoseNetworkInfo info() const override { return shared_->info; }
  void SetImage(const cv::Mat& image_input) override {
    if (image_input.type() != CV_32FC3 || image_input.cols != shared_->info.input_width ||
        image_input.rows != shared_->info.input_height) {
      throw std::invalid_argument("FakeNetwork: an image of the wrong type or size");
    }
    shared_->log->images.push_back(image_input.clone());
  }

  // The flow that step k's flow_correction gives each occupied pixel: the pixel back-projected
  // at its depth (z, pixel centres at integers), moved, projected again.
  PoseNetworkOutput Run(const cv::Mat& depth_input, const PoseQuery& query) override {
    FakeNetworkLog& log = *shared_->log;
    const size_t k = std::min(log.calls.size(), shared_->script.size() - 1);
    const ScriptedStep& step = shared_->script[k];
    RecordedCall call;
    call.query = query;
    PoseNetworkOutput out;
    out.correction = step.mlp_correction;
    const PinholeCamera& c = shared_->camera;
    if (query.flow) {
      out.flow_x_px = cv::Mat::zeros(depth_input.size(), CV_32F);
      out.flow_y_px = cv::Mat::zeros(depth_input.size(), CV_32F);
      out.heat = cv::Mat::zeros(depth_input.size(), CV_32F);
    }
    std::mt19937_64 rng(k + 1);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int y = 0; y < depth_input.rows; ++y) {
      for (int x = 0; x < depth_input.cols; ++x) {
        const double z_m = 100.0 * depth_input.at<float>(y, x);
        if (z_m <= 0.0) continue;
        ++call.occupied_pixels;
        if (!query.flow) continue;
        const Eigen::Vector3d p = c.BackProject(Eigen::Vector2d(x, y), z_m);
        Eigen::Vector2d to = c.Project(step.flow_correction * p);
        if (u(rng) < step.outlier_fraction) {
          const double angle = 2.0 * M_PI * u(rng), length = 40.0 + 40.0 * u(rng);
          to = Eigen::Vector2d(x + length * std::cos(angle), y + length * std::sin(angle));
        }
        out.flow_x_px.at<float>(y, x) = static_cast<float>(to.x() - x);
        out.flow_y_px.at<float>(y, x) = static_cast<float>(to.y() - y);
        out.heat.at<float>(y, x) = 1.0f;
      }
    }
    if (query.flow && call.occupied_pixels > 0) out.heat /= call.occupied_pixels;
    log.calls.push_back(call);
    log.call_network.push_back(id_);
    return out;
  }

 private:
  std::shared_ptr<const Shared> shared_;
  int id_;
};

}  // namespace

PoseNetworkSource FakeNetworks(const PinholeCamera& camera, std::vector<ScriptedStep> script,
                               std::shared_ptr<FakeNetworkLog> log, bool has_coarse_level) {
  if (script.empty()) throw std::invalid_argument("FakeNetworks: an empty script");
  auto shared = std::make_shared<Shared>();
  shared->camera = camera;
  shared->script = std::move(script);
  shared->log = std::move(log);
  shared->info.input_width = camera.width;
  shared->info.input_height = camera.height;
  shared->info.has_coarse_level = has_coarse_level;
  PoseNetworkSource source;
  source.info = shared->info;
  source.load = [shared](const std::string& checkpoint) -> std::unique_ptr<PoseNetwork> {
    shared->log->loaded.push_back(checkpoint);
    return std::make_unique<FakeNetwork>(shared, static_cast<int>(shared->log->loaded.size()) - 1);
  };
  return source;
}

}  // namespace lhmap::test
