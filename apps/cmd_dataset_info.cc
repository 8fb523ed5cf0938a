// lhmap dataset-info ROOT --sequence XX [--json]: what the KITTI devkit would tell about a
// sequence.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_common.h"
#include "lhmap/core/kitti.h"

namespace lhmap::cli {
namespace {

struct DatasetInfoArgs {
  std::string root;
  std::string sequence = "00";
  bool json = false;
};

std::string Format(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

void Run(const DatasetInfoArgs& args) {
  const KittiSequence seq(args.root, args.sequence);
  const PinholeCamera& cam = seq.camera2();
  const Matrix3x4d cam2_from_velo = seq.calibration().Cam2FromVeloMatrix();
  if (args.json) {
    nlohmann::ordered_json j;
    j["sequence"] = seq.sequence();
    j["root"] = seq.root();
    j["frames"] = seq.size();
    j["image_width"] = cam.width;
    j["image_height"] = cam.height;
    j["camera2"] = {{"fx", cam.fx}, {"fy", cam.fy}, {"cx", cam.cx}, {"cy", cam.cy}};
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 3; ++r) {
      rows.push_back(
          {cam2_from_velo(r, 0), cam2_from_velo(r, 1), cam2_from_velo(r, 2), cam2_from_velo(r, 3)});
    }
    j["cam2_from_velo"] = rows;
    j["has_poses"] = seq.has_poses();
    j["trajectory_length_m"] = seq.TrajectoryLength();
    j["duration_s"] = seq.times().back() - seq.times().front();
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::ostringstream os;
  os << "sequence             " << seq.sequence() << "\n"
     << "root                 " << seq.root() << "\n"
     << "frames               " << seq.size() << "\n"
     << "image_size           " << cam.width << " " << cam.height << "\n"
     << "camera2_fx_fy_cx_cy  " << Format(cam.fx) << " " << Format(cam.fy) << " " << Format(cam.cx)
     << " " << Format(cam.cy) << "\n"
     << "cam2_from_velo       (3x4, row-major)\n";
  for (int r = 0; r < 3; ++r) {
    os << "                    ";
    for (int c = 0; c < 4; ++c) os << " " << Format(cam2_from_velo(r, c));
    os << "\n";
  }
  os << "has_poses            " << (seq.has_poses() ? "true" : "false") << "\n"
     << "trajectory_length_m  " << Format(seq.TrajectoryLength()) << "\n"
     << "duration_s           " << Format(seq.times().back() - seq.times().front()) << "\n";
  std::cout << os.str();
}

}  // namespace

void RegisterDatasetInfo(CLI::App& app) {
  auto args = std::make_shared<DatasetInfoArgs>();
  CLI::App* sub = app.add_subcommand(
      "dataset-info",
      "Summarise a KITTI odometry sequence: frames, image size, camera-2 intrinsics, "
      "cam2_from_velo and trajectory length (docs/cli.md#dataset-info)");
  sub->add_option("root", args->root, "Dataset root holding sequences/ and poses/")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name, e.g. 00")->capture_default_str();
  sub->add_flag("--json", args->json, "Print JSON instead of text");
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
