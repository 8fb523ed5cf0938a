#include "lhmap/nn/torch_pose_network.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "lhmap/nn/pose_net.h"
#include "lhmap/nn/tensor_image.h"

namespace lhmap::nn {
namespace {

PoseNetworkInfo InfoOf(const PoseNetOptions& o) {
  PoseNetworkInfo info;
  info.input_width = o.input_width;
  info.input_height = o.input_height;
  info.has_coarse_level = o.flow_decoder == "match" && o.match_coarse_displacement > 0;
  return info;
}

// One CV_32F plane of a [H, W] CPU tensor (a copy).
cv::Mat PlaneToMat(const torch::Tensor& plane) {
  const torch::Tensor p = plane.to(torch::kCPU).contiguous();
  return cv::Mat(static_cast<int>(p.size(0)), static_cast<int>(p.size(1)), CV_32F,
                 const_cast<float*>(p.data_ptr<float>()))
      .clone();
}

// A [h, w] plane resized bilinearly to width x height with half-pixel centres (what
// F::interpolate's bilinear mode without align_corners computes).
cv::Mat ResizedPlane(const torch::Tensor& plane, int width, int height) {
  cv::Mat out;
  cv::resize(PlaneToMat(plane), out, cv::Size(width, height), 0.0, 0.0, cv::INTER_LINEAR);
  return out;
}

// A loaded PoseNet. The image's feature pyramid and its matching descriptors depend on the weights
// and the image only: they are encoded at the first Run after SetImage (counted in that pass's
// network time) and reused.
class TorchPoseNetwork : public PoseNetwork {
 public:
  TorchPoseNetwork(const PoseNetOptions& options, const std::string& device,
                   const std::string& checkpoint)
      : net_(options),
        device_(device),
        info_(InfoOf(options)),
        match_decoder_(options.flow_decoder == "match") {
    LoadCheckpoint(checkpoint, net_);
    net_->to(device_);
    net_->eval();
  }

  PoseNetworkInfo info() const override { return info_; }

  void SetImage(const cv::Mat& image_input) override {
    CheckInput(image_input, CV_32FC3, "image");
    rgb_ = ImageToChw(image_input).unsqueeze(0).to(device_);
    image_features_.clear();
  }

  PoseNetworkOutput Run(const cv::Mat& depth_input, const PoseQuery& query) override {
    if (!rgb_.defined()) throw std::invalid_argument("PoseNetwork::Run before SetImage");
    CheckInput(depth_input, CV_32F, "depth");
    torch::NoGradGuard no_grad;
    if (image_features_.empty()) image_features_ = net_->EncodeImage(rgb_);
    if (query.flow) net_->AppendImageDescriptors(&image_features_);  // once per image
    const torch::Tensor depth = ImageToChw(depth_input).unsqueeze(0).to(device_);
    FlowRequest request;
    request.flow = query.flow;
    request.match_displacement = query.match_displacement;
    request.from_coarse = query.from_coarse;
    request.fine_level = query.fine_level;
    request.coarse_logits = false;  // only training's loss reads them
    // The match decoder's flow and heat come on its grid and are resized here (OpenCV's resize
    // is several times faster than LibTorch's on these planes; docs/network.md).
    request.input_size = !match_decoder_;
    const PoseNetOutput out = net_->ForwardEncoded(image_features_, depth, request);
    PoseNetworkOutput result;
    result.correction = PredictedCorrection(out, 0);
    if (query.flow && match_decoder_) {
      const int w = info_.input_width, h = info_.input_height;
      result.flow_x_px = ResizedPlane(out.grid_flow_px[0][0], w, h);
      result.flow_y_px = ResizedPlane(out.grid_flow_px[0][1], w, h);
      // NormalisedWeights of pose_net.cc: clamped at 0, divided by the sum.
      cv::Mat heat = ResizedPlane(out.grid_confidence[0][0], w, h);
      cv::max(heat, 0.0, heat);
      heat /= std::max(cv::sum(heat)[0], 1e-12);
      result.heat = heat;
    } else if (query.flow) {
      result.flow_x_px = PlaneToMat(out.flow_px[0][0]);
      result.flow_y_px = PlaneToMat(out.flow_px[0][1]);
      result.heat = PlaneToMat(out.heat[0][0]);
    }
    return result;
  }

 private:
  void CheckInput(const cv::Mat& m, int type, const char* what) const {
    if (m.type() != type || m.cols != info_.input_width || m.rows != info_.input_height ||
        !m.isContinuous()) {
      throw std::invalid_argument(std::string("PoseNetwork: the ") + what + " input must be " +
                                  (type == CV_32F ? "CV_32F" : "CV_32FC3") + " of " +
                                  std::to_string(info_.input_width) + "x" +
                                  std::to_string(info_.input_height) + ", got " +
                                  std::to_string(m.cols) + "x" + std::to_string(m.rows));
    }
  }

  PoseNet net_;
  torch::Device device_;
  PoseNetworkInfo info_;
  bool match_decoder_;
  torch::Tensor rgb_;
  std::vector<torch::Tensor> image_features_;
};

}  // namespace

PoseNetworkSource TorchPoseNetworks(const PoseNetOptions& network,
                                    const TorchRuntimeOptions& runtime) {
  network.Check();
  const std::string device = ConfigureTorchRuntime(runtime);
  PoseNetworkSource source;
  source.info = InfoOf(network);
  source.load = [network, device](const std::string& checkpoint) {
    return std::make_unique<TorchPoseNetwork>(network, device, checkpoint);
  };
  return source;
}

}  // namespace lhmap::nn
