// Long-run check of the localizer (docs/localizer.md, "Long runs"): localizes N frames in one
// process, cycling over a sequence, each from a seeded perturbation of its ground truth, and
// prints the resident memory every `--every` frames, the growth after warm-up and the median time
// per frame.
//
//   localizer_long_run --dataset out/demo/dataset --map out/demo/demo.lhmap --frames 1000
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "lhmap/core/kitti.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/nn/torch_pose_network.h"
#include "lhmap/pipeline/localizer.h"

namespace {

// Resident set size in MiB (Linux /proc).
double ResidentMiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return -1.0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Localize many frames in one process and report resident memory over time"};
  std::string dataset, sequence = "00", map, model = "models/posenet_cpu.ckpt", mode = "hybrid";
  int frames = 1000, every = 100, warmup = 100;
  double max_t = 2.0, max_r = 10.0;
  app.add_option("--dataset", dataset, "KITTI dataset root")->required();
  app.add_option("--sequence", sequence)->capture_default_str();
  app.add_option("--map", map, "LHMap file or PCD")->required();
  app.add_option("--model", model)->capture_default_str();
  app.add_option("--mode", mode, "mlp | ceres | hybrid")->capture_default_str();
  app.add_option("--frames", frames, "Frames to localize")->capture_default_str();
  app.add_option("--every", every, "Report memory every this many frames")->capture_default_str();
  app.add_option("--warmup", warmup, "Growth is measured from this frame on")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    const lhmap::KittiSequence seq(dataset, sequence);
    lhmap::pipeline::LocalizerOptions options;
    if (!lhmap::EnumFromString(mode, &options.mode)) {
      throw std::invalid_argument("--mode must be mlp, ceres or hybrid, got '" + mode + "'");
    }
    options.models = {model};
    lhmap::pipeline::Localizer localizer(
        options,
        lhmap::nn::TorchPoseNetworks(lhmap::nn::PoseNetOptions::Preset("cpu"),
                                     lhmap::nn::TorchRuntimeOptions()),
        lhmap::ReadLocalizationMap(map), seq.calibration().Cam2FromVelo());
    std::mt19937_64 rng(1);
    std::vector<double> ms;
    double rss_warm = -1.0, rss_peak = 0.0;
    std::printf("| frames | resident MiB |\n|---|---|\n| 0 | %.1f |\n", ResidentMiB());
    for (int i = 1; i <= frames; ++i) {
      const size_t f = static_cast<size_t>(i - 1) % seq.size();
      const lhmap::Rigid3d gt = seq.Cam2FromMap(f);
      const lhmap::Rigid3d init = lhmap::SamplePerturbation(rng, max_t, max_r) * gt;
      const cv::Mat image = seq.ReadImage(f);
      const auto t0 = std::chrono::steady_clock::now();
      localizer.Localize(image, seq.camera2(), init);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      const double rss = ResidentMiB();
      rss_peak = std::max(rss_peak, rss);
      if (i == warmup) rss_warm = rss;
      if (i % every == 0) std::printf("| %d | %.1f |\n", i, rss);
      std::fflush(stdout);
    }
    std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
    std::printf(
        "\nresident memory after %d frames: %.1f MiB, peak %.1f MiB, growth since frame %d: "
        "%+.1f MiB; median %.1f ms per frame (%s, 3 passes)\n",
        frames, ResidentMiB(), rss_peak, warmup, ResidentMiB() - rss_warm, ms[ms.size() / 2],
        mode.c_str());
  } catch (const std::exception& e) {
    std::cerr << "localizer_long_run: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
