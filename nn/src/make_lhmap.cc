#include "lhmap/nn/make_lhmap.h"

#include <algorithm>
#include <random>

#include "lhmap/core/config.h"
#include "lhmap/core/progress.h"
#include "lhmap/nn/tensor_image.h"

namespace lhmap::nn {

void MakeLHMapOptions::Check() const {
  CheckOneOf("select", select, {"network", "random"});
  CheckInRange("points_per_frame", points_per_frame, 1, 1e7);
  CheckInRange("frame_step", frame_step, 1, 1e6);
}

LHMapFile MakeLHMap(const SequenceSamples& samples, const std::string& checkpoint,
                    const LHMapNetOptions& lhmap, const PoseNetOptions& network,
                    const MakeLHMapOptions& o, bool progress) {
  o.Check();
  const bool random = o.select == "random";
  LHMapNet net{nullptr};
  if (!random) {
    LHMapNetOptions with_n = lhmap;
    with_n.top_n = o.points_per_frame;
    net = LHMapNet(with_n, network);
    LoadModuleCheckpoint(checkpoint, *net, LHMapNetIdentity(with_n, network));
    net->eval();
  }
  const PointMap& map = samples.map();
  std::vector<uint8_t> keep(map.size(), 0);
  const size_t frames = (samples.size() + o.frame_step - 1) / o.frame_step;
  ProgressBar bar("make-lhmap " + samples.sequence().sequence(), frames, progress);
  size_t done = 0;
  for (size_t f = 0; f < samples.size(); f += o.frame_step) {
    std::mt19937_64 rng(static_cast<uint64_t>(o.seed) * 1000003u + f);
    const MappingSample m = samples.BuildMapping(f, rng);
    std::vector<cv::Point> selected;
    if (random) {
      std::vector<cv::Point> visible;
      cv::findNonZero(m.both_visible > 0, visible);
      std::shuffle(visible.begin(), visible.end(), rng);
      visible.resize(std::min<size_t>(visible.size(), o.points_per_frame));
      selected = visible;
    } else {
      torch::NoGradGuard no_grad;
      const LHMapNetOutput out =
          net->forward(ImageToChw(m.base.rgb).unsqueeze(0), ImageToChw(m.base.depth).unsqueeze(0),
                       ImageToChw(m.gt_depth).unsqueeze(0), ImageToChw(m.both_visible).unsqueeze(0),
                       ImageToChw(m.gt_to_init).unsqueeze(0));
      const torch::Tensor mask = out.selected_gt[0][0].contiguous();
      const cv::Mat selected_mask(static_cast<int>(mask.size(0)), static_cast<int>(mask.size(1)),
                                  CV_32F, mask.data_ptr<float>());
      cv::findNonZero(selected_mask > 0, selected);
    }
    for (const cv::Point& p : selected) {
      const int32_t id = m.gt_map_index.at<int32_t>(p);
      if (id >= 0) keep[id] = 1;
    }
    bar.Update(++done);
  }
  bar.Finish();
  LHMapFile out;
  out.source_points = map.size();
  out.points_per_frame = static_cast<uint32_t>(o.points_per_frame);
  out.selection = o.select;
  for (size_t i = 0; i < map.size(); ++i) {
    if (!keep[i]) continue;
    out.points.points.push_back(map.points[i]);
    out.points.intensity.push_back(map.intensity[i]);
    out.source_index.push_back(static_cast<uint32_t>(i));
  }
  return out;
}

}  // namespace lhmap::nn
