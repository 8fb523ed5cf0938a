// The `lhmap` CLI as a user runs it: exit codes, one clear error line, stable output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "lhmap/core/config.h"
#include "lhmap/core/io.h"
#include "lhmap/core/kitti.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/core/point_map.h"
#include "lhmap/pipeline/ground.h"
#include "test_util.h"

namespace lhmap {
namespace {

struct CliRun {
  int exit_code;
  std::string out;  // stdout and stderr together
};

CliRun RunCli(const std::string& args) {
  const std::string command = std::string(LHMAP_CLI_PATH) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  CliRun r{-1, ""};
  if (!pipe) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(Cli, HelpListsSubcommands) {
  const CliRun r = RunCli("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("dataset-info"), std::string::npos);
  EXPECT_NE(r.out.find("posegraph-demo"), std::string::npos);
  EXPECT_EQ(RunCli("dataset-info --help").exit_code, 0);
  EXPECT_NE(RunCli("no-such-command").exit_code, 0);
}

// --print-config reads no input, so it needs none of the inputs a command requires to run.
TEST(Cli, PrintConfigNeedsNoInputs) {
  for (const std::string command :
       {"localize", "build-map", "refine-poses", "calibrate-ground", "overlay", "project",
        "make-lhmap", "simulate", "posegraph-demo"}) {
    const CliRun r = RunCli(command + " --print-config");
    EXPECT_EQ(r.exit_code, 0) << command << ": " << r.out;
    EXPECT_EQ(r.out.find("required"), std::string::npos) << command << ": " << r.out;
  }
  // Without it the inputs are still required.
  const CliRun r = RunCli("overlay --frame 1");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("--dataset is required"), std::string::npos) << r.out;
}

// Every config the project ships loads with its command: known keys, values in range (a renamed
// or retired key, or a bad value, is an error there).
TEST(Cli, EveryShippedConfigLoads) {
  namespace fs = std::filesystem;
  const fs::path configs = fs::path(LHMAP_SOURCE_DIR) / "configs";
  const std::vector<std::pair<std::string, std::string>> command_of = {
      {"eval", "evaluate"}, {"train", "train"}, {"sim", "simulate"}};
  int checked = 0;
  for (const auto& [folder, command] : command_of) {
    for (const fs::directory_entry& e : fs::directory_iterator(configs / folder)) {
      if (e.path().extension() != ".yaml") continue;
      const CliRun r = RunCli(command + " --config " + e.path().string() + " --print-config");
      EXPECT_EQ(r.exit_code, 0) << e.path() << ": " << r.out;
      ++checked;
    }
  }
  // The top-level ones (localize requires its inputs on the command line; --print-config reads
  // none of them).
  const std::string localize = "localize --dataset unused --map unused --out unused";
  const std::vector<std::pair<std::string, std::string>> top_level = {
      {"localize.yaml", localize},
      {"localize_kitti.yaml", localize},
      {"localize_kitti_tracking.yaml", localize},
      {"refiner.yaml", localize},
      {"posegraph_demo.yaml", "posegraph-demo"},
      {"make_lhmap.yaml", "make-lhmap --dataset unused --out unused"}};
  for (const auto& [name, command] : top_level) {
    const CliRun r = RunCli(command + " --config " + (configs / name).string() + " --print-config");
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.out;
  }
  EXPECT_GT(checked, 20);
}

TEST(Cli, DatasetInfoTextAndJson) {
  test::TempDir dir;
  test::KittiFixtureOptions o;
  o.num_frames = 5;
  test::WriteKittiFixture(dir.path(), o);
  CliRun r = RunCli("dataset-info " + dir.path() + " --sequence 00");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("frames               5\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("image_size           64 20\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("camera2_fx_fy_cx_cy  718.856 718.856 607.1928 185.2157\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("trajectory_length_m  4\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" 0.0479539786"), std::string::npos) << r.out;  // cam2_from_velo t_x

  r = RunCli("dataset-info " + dir.path() + " --sequence 00 --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], 5);
  EXPECT_EQ(j["image_width"], 64);
  EXPECT_DOUBLE_EQ(j["camera2"]["cx"].get<double>(), 607.1928);
  EXPECT_NEAR(j["cam2_from_velo"][0][3].get<double>(), 0.047953978595321786, 1e-12);
  EXPECT_NEAR(j["cam2_from_velo"][2][3].get<double>(), -0.28841710386860003, 1e-12);
  EXPECT_NEAR(j["trajectory_length_m"].get<double>(), 4.0, 1e-9);
}

TEST(Cli, DatasetInfoBadInputIsOneClearLine) {
  test::TempDir dir;
  CliRun r = RunCli("dataset-info " + dir.path() + "/missing");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("lhmap: error: " + dir.path() + "/missing: dataset root folder not found"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  test::WriteKittiFixture(dir.path(), {});
  test::WriteText(dir / "poses/00.txt", "1 0 0 0 0 1 0 0 0 0 1\n");
  r = RunCli("dataset-info " + dir.path());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("poses/00.txt:1: expected 12 numbers"), std::string::npos) << r.out;
}

TEST(Cli, PoseGraphDemoConfigAndOverrides) {
  test::TempDir dir;
  CliRun r = RunCli("posegraph-demo --set posegraph.num_poses=120 --out " + dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("ATE (RMSE of positions)"), std::string::npos);
  EXPECT_EQ(ReadKittiPoses(dir / "optimized.txt").size(), 120u);
  test::WriteText(dir / "bad.yaml", "posegraph:\n  num_poses: 100\n  typo_key: 3\n");
  r = RunCli("posegraph-demo --config " + dir / "bad.yaml");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find(dir / "bad.yaml" + ":3: unknown key 'posegraph.typo_key'"),
            std::string::npos)
      << r.out;
  r = RunCli("posegraph-demo --set posegraph.step_m=-1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("posegraph.step_m must be > 0, got -1"), std::string::npos) << r.out;
  test::WriteText(dir / "other.yaml", "refiner: {}\n");
  r = RunCli("posegraph-demo --config " + dir / "other.yaml");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("unknown section 'refiner'"), std::string::npos) << r.out;
  r = RunCli("posegraph-demo --set posegraph.seed=3 --print-config");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("seed: 3"), std::string::npos) << r.out;
}

TEST(Cli, SimulateBuildMapProjectOverlay) {
  test::TempDir dir;
  const std::string tiny = std::string(LHMAP_SOURCE_DIR) + "/configs/sim/tiny.yaml";
  CliRun r =
      RunCli("simulate --config " + tiny + " --set sim.frames=[3] --quiet --out " + dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "simulation.yaml"));
  r = RunCli("dataset-info " + dir.path());
  EXPECT_NE(r.out.find("frames               3\n"), std::string::npos) << r.out;

  r = RunCli("build-map --dataset " + dir.path() + " --quiet --out " + dir / "map.pcd");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("3 scans"), std::string::npos) << r.out;
  EXPECT_GT(ReadPcd(dir / "map.pcd").size(), 1000u);

  r = RunCli("project --dataset " + dir.path() + " --frame 1 --map " + dir / "map.pcd" +
             " --perturb 0.3,1.5 --seed 2 --out-depth " + dir / "depth.png");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const cv::Mat depth = cv::imread(dir / "depth.png", cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(depth.type(), CV_16U);
  EXPECT_EQ(depth.cols, 620);
  EXPECT_GT(cv::countNonZero(depth), 1000);

  r = RunCli("overlay --dataset " + dir.path() + " --frame 1 --map " + dir / "map.pcd" +
             " --score --out " + dir / "overlay.png");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("alignment_score "), std::string::npos) << r.out;
  EXPECT_EQ(cv::imread(dir / "overlay.png").cols, 620);
  r = RunCli("overlay --dataset " + dir.path() + " --frame 0 --score");  // the frame's own scan
  EXPECT_EQ(r.exit_code, 0) << r.out;
  // --poses replaces the dataset's poses: the same file gives the same score, a missing one is
  // named.
  const std::string score = r.out.substr(r.out.find("alignment_score "));
  r = RunCli("overlay --dataset " + dir.path() + " --frame 0 --score --poses " +
             dir / "poses/00.txt");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find(score), std::string::npos) << r.out;
  r = RunCli("overlay --dataset " + dir.path() + " --frame 0 --score --poses " +
             dir / "missing.txt");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("missing.txt"), std::string::npos) << r.out;
}

TEST(Cli, TrainWritesCheckpointAndLogs) {
  test::TempDir dir;
  test::SimulateTiny(dir / "data", 4);
  test::WriteText(dir / "train.yaml",
                  "train: {dataset: " + dir / "data" +
                      ", train_sequences: ['00'], val_sequence: '00', val_frames: 2, "
                      "batch_size: 2, epochs: 1, out_dir: " +
                      dir / "out" +
                      "}\n"
                      "network: {preset: cpu, input_height: 64, input_width: 192, "
                      "encoder_channels: [4, 8, 8, 16, 16, 16], dense_channels: [16, 8], "
                      "embedding_channels: 32, mlp_hidden: 32, flow_head_channels: 8}\n"
                      "samples: {resize_scale: 0.3}\n");
  CliRun r = RunCli("train --config " + dir / "train.yaml" + " --max-steps 1 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("trained 1 steps"), std::string::npos) << r.out;
  for (const char* f : {"checkpoint.ckpt", "log.csv", "validation.csv", "loss.png", "train.yaml"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "out" + "/" + f)) << f;
  }
  // Resumed: this run's steps; resumed at the end: nothing to train and no file touched.
  r = RunCli("train --config " + dir / "train.yaml" +
             " --max-steps 2 --set train.resume=true --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("trained steps 2 to 2 (resumed)"), std::string::npos) << r.out;
  const std::string log = ReadTextFile(dir / "out" + "/log.csv");
  r = RunCli("train --config " + dir / "train.yaml" +
             " --max-steps 2 --set train.resume=true --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("nothing to train"), std::string::npos) << r.out;
  EXPECT_EQ(ReadTextFile(dir / "out" + "/log.csv"), log);
  r = RunCli("train --config " + dir / "train.yaml" + " --set network.preset=gpu");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("network.preset must be one of {paper, cpu}"), std::string::npos) << r.out;

  // --poses SEQ=FILE: the file is what training reads (a short one is named), and it is recorded.
  WriteKittiPoses(dir / "short.txt", {Rigid3d()});
  r = RunCli("train --config " + dir / "train.yaml" + " --poses 00=" + dir / "short.txt" +
             " --max-steps 1 --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("short.txt"), std::string::npos) << r.out;
  r = RunCli("train --config " + dir / "train.yaml" + " --poses 00=" + dir / "p.txt" +
             " --print-config");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("val_poses: " + dir / "p.txt"), std::string::npos) << r.out;
  r = RunCli("train --config " + dir / "train.yaml" + " --poses 07=" + dir / "p.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("sequence 07 is neither a training sequence nor the validation sequence"),
            std::string::npos)
      << r.out;
}

TEST(Cli, MakeLHMapRandomBaseline) {
  test::TempDir dir;
  test::SimulateTiny(dir / "data", 2);
  CliRun r = RunCli("make-lhmap --dataset " + dir / "data" +
                    " --select random --points-per-frame 500 --quiet --out " + dir / "s.lhmap");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("LHMap (random, 500 per frame)"), std::string::npos) << r.out;
  EXPECT_LE(ReadLHMap(dir / "s.lhmap").points.size(), 1000u);
  EXPECT_EQ(ReadPcd(dir / "s.lhmap.pcd").size(), ReadLHMap(dir / "s.lhmap").points.size());
  // By default version 3, without source indices; --format-version 2 writes the same points with
  // them, in more bytes; --compact is the default's name.
  EXPECT_EQ(ReadTextFile(dir / "s.lhmap").substr(0, 8), std::string("LHMAP\0v3", 8));
  EXPECT_TRUE(ReadLHMap(dir / "s.lhmap").source_index.empty());
  r = RunCli("make-lhmap --dataset " + dir / "data" +
             " --select random --points-per-frame 500 --format-version 2 --quiet --out " +
             dir / "v2.lhmap");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(ReadTextFile(dir / "v2.lhmap").substr(0, 8), std::string("LHMAP\0v2", 8));
  EXPECT_EQ(ReadLHMap(dir / "v2.lhmap").source_index.size(),
            ReadLHMap(dir / "s.lhmap").points.size());
  EXPECT_LT(std::filesystem::file_size(dir / "s.lhmap"),
            std::filesystem::file_size(dir / "v2.lhmap"));
  r = RunCli("make-lhmap --dataset " + dir / "data" +
             " --select random --points-per-frame 500 --compact --quiet --out " + dir / "c.lhmap");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(ReadTextFile(dir / "c.lhmap"), ReadTextFile(dir / "s.lhmap"));
  r = RunCli("make-lhmap --dataset " + dir / "data" +
             " --select random --compact --format-version 2 --quiet --out " + dir / "x.lhmap");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("--compact is --format-version 3"), std::string::npos) << r.out;
  // A point budget, into a folder that does not exist yet; the sizes and the time are printed.
  r = RunCli("make-lhmap --dataset " + dir / "data" +
             " --select random --points-per-frame 500 --max-points 300 --quiet --out " +
             dir / "new/cut.lhmap");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(ReadLHMap(dir / "new/cut.lhmap").points.size(), 300u);
  EXPECT_NE(r.out.find("LHMap (random, 500 per frame, at most 300): 300 points ("),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("% smaller), "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" ms per frame"), std::string::npos) << r.out;
  // An edge layer needs no model and prints no points per frame.
  r = RunCli("make-lhmap --dataset " + dir / "data" + " --select edges --quiet --out " +
             dir / "e.lhmap");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("edge layer (edges): "), std::string::npos) << r.out;
  EXPECT_EQ(ReadLHMap(dir / "e.lhmap").selection, "edges");
  EXPECT_GT(ReadLHMap(dir / "e.lhmap").points.size(), 0u);
  r = RunCli("make-lhmap --dataset " + dir / "data" + " --out " + dir / "t.lhmap");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("--model is required"), std::string::npos) << r.out;
}

TEST(Cli, MakeLHMapWithTheShippedNetwork) {
  // The shipped LHMap network loads with its config and cuts a sequence's map to a budget.
  test::TempDir dir;
  test::SimulateTiny(dir / "data", 2);
  const std::string source = LHMAP_SOURCE_DIR;
  const CliRun r = RunCli("make-lhmap --dataset " + dir / "data" + " --config " + source +
                          "/configs/make_lhmap.yaml --model " + source +
                          "/models/lhmap_cpu.ckpt --points-per-frame 400 --max-points 500 --quiet"
                          " --out " +
                          dir / "n.lhmap");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("LHMap (network, 400 per frame, at most 500): "), std::string::npos)
      << r.out;
  const LHMapFile lhmap = ReadLHMap(dir / "n.lhmap");
  EXPECT_EQ(lhmap.selection, "network");
  EXPECT_GT(lhmap.points.size(), 100u);
  EXPECT_LE(lhmap.points.size(), 500u);
  // The same choice made per image tile (make_lhmap.image_tile_px) says so and keeps the budget.
  const CliRun tiled =
      RunCli("make-lhmap --dataset " + dir / "data" + " --config " + source +
             "/configs/make_lhmap.yaml --model " + source +
             "/models/lhmap_cpu.ckpt --points-per-frame 400 --max-points 500 --quiet"
             " --set make_lhmap.image_tile_px=16 --out " +
             dir / "t.lhmap");
  ASSERT_EQ(tiled.exit_code, 0) << tiled.out;
  EXPECT_NE(tiled.out.find("LHMap (network, 400 per frame by 16 px image tiles, at most 500): "),
            std::string::npos)
      << tiled.out;
  const LHMapFile by_tiles = ReadLHMap(dir / "t.lhmap");
  EXPECT_GT(by_tiles.points.size(), 100u);
  EXPECT_LE(by_tiles.points.size(), 500u);
}

TEST(Cli, BadInputGivesOneLineAndNoPartialOutput) {
  test::TempDir dir;
  const std::string tiny = std::string(LHMAP_SOURCE_DIR) + "/configs/sim/tiny.yaml";
  ASSERT_EQ(
      RunCli("simulate --config " + tiny + " --set sim.frames=[2] --quiet --out " + dir.path())
          .exit_code,
      0);
  test::WriteText(dir / "bad.pcd", "garbage\n");
  CliRun r = RunCli("overlay --dataset " + dir.path() + " --map " + dir / "bad.pcd" + " --out " +
                    dir / "o.png");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("bad.pcd"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "o.png"));
  r = RunCli("project --dataset " + dir.path() + " --frame 7 --out-depth " + dir / "d.png");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("frame 7 is out of range"), std::string::npos) << r.out;
  r = RunCli("project --dataset " + dir.path() + " --perturb 1 --out-depth " + dir / "d.png");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("--perturb '1'"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "d.png"));
  // An output folder that cannot be made (a file stands in its way) is named before the work; a
  // missing one is made.
  test::WriteText(dir / "plain", "a file\n");
  r = RunCli("build-map --dataset " + dir.path() + " --out " + dir / "plain/map.pcd --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("plain: output folder is not writable"), std::string::npos) << r.out;
  r = RunCli("build-map --dataset " + dir.path() + " --out " + dir / "new/map.pcd --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "new/map.pcd"));
  r = RunCli("simulate --config " + tiny + " --set sim.lidar.beams=1 --out " + dir / "x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("sim.lidar.beams must be in [2, 256], got 1"), std::string::npos) << r.out;
  // --poses: a file of the wrong length, or none, is named; refine-poses writes nothing then.
  test::WriteText(dir / "short.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
  r = RunCli("build-map --dataset " + dir.path() + " --poses " + dir / "short.txt" +
             " --quiet --out " + dir / "m.pcd");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("short.txt"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "m.pcd"));
  r = RunCli("refine-poses --dataset " + dir.path() + " --poses " + dir / "missing.txt" +
             " --quiet --out " + dir / "refined.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("missing.txt"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "refined.txt"));
  r = RunCli("refine-poses --dataset " + dir.path() + " --set refine_poses.method=icp --out " +
             dir / "refined.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("'refine_poses.method': expected gicp or ndt, got 'icp'"), std::string::npos)
      << r.out;
}

// refine-poses end to end on two simulated frames: KITTI poses out, the overlap before and after.
TEST(Cli, RefinePosesWritesKittiPosesAndTheOverlap) {
  test::TempDir dir;
  const std::string tiny = std::string(LHMAP_SOURCE_DIR) + "/configs/sim/tiny.yaml";
  ASSERT_EQ(
      RunCli("simulate --config " + tiny + " --set sim.frames=[3] --quiet --out " + dir.path())
          .exit_code,
      0);
  const CliRun r = RunCli("refine-poses --dataset " + dir.path() +
                          " --set overlap.frame_gap=1 --quiet --out " + dir / "refined.txt");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("point-to-plane overlap of scans 1 frames apart"), std::string::npos)
      << r.out;
  EXPECT_EQ(ReadKittiPoses(dir / "refined.txt").size(), 3u);
}

// calibrate-ground end to end on three simulated frames (the simulator's LiDAR rides 1.73 m above
// a flat road): the written `ground` section loads back with the tilt spread as its tolerance, a
// frame range beyond the sequence is one error line.
TEST(Cli, CalibrateGroundWritesTheRigsGroundSection) {
  test::TempDir dir;
  test::SimulateTiny(dir.path(), 3);
  ASSERT_EQ(
      RunCli("build-map --dataset " + dir.path() + " --quiet --out " + dir / "map.pcd").exit_code,
      0);
  const std::string common =
      "calibrate-ground --dataset " + dir.path() + " --map " + dir / "map.pcd";
  CliRun r = RunCli(common + " --out " + dir / "ground.yaml");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("road plane below camera 2 on 3 of 3 frames"), std::string::npos) << r.out;
  Config written = Config::FromFile(dir / "ground.yaml");
  pipeline::GroundOptions g;
  written.Load("ground", &g);
  EXPECT_TRUE(g.enabled);
  EXPECT_NEAR(g.height_m, 1.65, 0.1);  // the camera ~8 cm below the LiDAR
  EXPECT_LT(std::acos(-g.CameraUp().y()) * 180.0 / M_PI, 2.0);
  EXPECT_GT(g.tilt_tolerance_deg, 0.0);  // the frames' tilt spread, which a pose may keep
  EXPECT_EQ(g.tilt_tolerance_deg, g.sigma_tilt_deg);
  r = RunCli(common + " --last-frame 7 --out " + dir / "x.yaml");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("has frames 0 to 2"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.yaml"));
}

// CMRNet's LiDAR-SLAM CSV (map_from_velo rows) and a KITTI poses file that describe the same
// poses give the same map; a malformed row is one error line naming the file and line.
TEST(Cli, BuildMapFromCmrnetPosesEqualsTheKittiPoses) {
  test::TempDir dir;
  test::SimulateTiny(dir / "data", 3);
  const KittiSequence sequence(dir / "data", "00");
  std::vector<Rigid3d> map_from_cam0, map_from_velo;
  for (size_t i = 0; i < sequence.size(); ++i) {
    // A turn and an offset of the map frame, so that the two files differ in every number.
    map_from_cam0.push_back(Rigid3d::FromEulerXYZ({0.01, 0.3, -0.02}, {12, -3, 40}) *
                            sequence.map_from_cam0()[i]);
    map_from_velo.push_back(map_from_cam0.back() * sequence.calibration().cam0_from_velo);
  }
  WriteKittiPoses(dir / "poses.txt", map_from_cam0);
  WriteCmrnetPoses(dir / "kitti-00.csv", map_from_velo);
  const std::string csv = ReadTextFile(dir / "kitti-00.csv");
  const std::string build = "build-map --dataset " + dir / "data" + " --quiet --poses ";
  ASSERT_EQ(RunCli(build + dir / "poses.txt --out " + dir / "a.pcd").exit_code, 0);
  ASSERT_EQ(RunCli(build + dir / "kitti-00.csv --out " + dir / "b.pcd").exit_code, 0);
  const PointMap a = ReadPcd(dir / "a.pcd"), b = ReadPcd(dir / "b.pcd");
  ASSERT_GT(a.size(), 1000u);
  ASSERT_EQ(a.size(), b.size());
  constexpr double kSameMapM = 1e-5;  // float32 coordinates of one computation, two routes
  double largest = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    largest = std::max(largest, (a.points[i] - b.points[i]).cast<double>().norm());
  }
  EXPECT_LT(largest, kSameMapM);

  const size_t second_row = csv.find('\n') + 1;
  test::WriteText(dir / "bad.csv", csv.substr(0, csv.find('\n', second_row) + 1) + "000001,1,2\n");
  const CliRun r = RunCli(build + dir / "bad.csv --out " + dir / "c.pcd");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("bad.csv:3: expected 8 comma-separated"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "c.pcd"));
}

TEST(Cli, LocalizeAndEvaluateWithTheShippedModel) {
  test::TempDir dir;
  test::SimulateTiny(dir / "data", 3);
  ASSERT_EQ(
      RunCli("build-map --dataset " + dir / "data" + " --quiet --out " + dir / "map.pcd").exit_code,
      0);
  // The tiny sequence's images are already at the network's half scale.
  const std::string common = "--dataset " + dir / "data" + " --map " + dir / "map.pcd" +
                             " --set localizer.resize_scale=1 --set localizer.models=[" +
                             std::string(LHMAP_SOURCE_DIR) + "/models/posenet_cpu.ckpt] --quiet";
  CliRun r =
      RunCli("localize " + common + " --frame 1 --perturb 0.5,2 --seed 3 --out " +
             dir / "poses.txt --errors " + dir / "errors.csv --covariances " + dir / "cov.csv");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("localized 1 frame(s)"), std::string::npos) << r.out;
  EXPECT_EQ(ReadKittiPoses(dir / "poses.txt").size(), 1u);
  // The covariances: the header, then frame 1's status, flag and 36 entries of a covariance
  // whose diagonal is positive.
  const std::vector<std::string> cov_rows = SplitLines(ReadTextFile(dir / "cov.csv"));
  ASSERT_EQ(cov_rows.size(), 2u);
  EXPECT_EQ(cov_rows[0].rfind("frame,status,success,nees,c00,c01,", 0), 0u) << cov_rows[0];
  const std::vector<std::string> cov = test::SplitCsvFields(cov_rows[1]);
  ASSERT_EQ(cov.size(), 40u) << cov_rows[1];
  EXPECT_EQ(cov[0], "1");
  for (int k = 0; k < 6; ++k) EXPECT_GT(std::stod(cov[4 + 7 * k]), 0.0) << cov_rows[1];
  const std::string errors = ReadTextFile(dir / "errors.csv");
  EXPECT_EQ(errors.rfind("frame,pass,translation_error_m,rotation_error_deg,success,"
                         "mlp_translation_error_m,mlp_rotation_error_deg,correspondences,inliers,"
                         "held,forward_shift_m,ground_snapped,reason\n",
                         0),
            0u);
  EXPECT_EQ(std::count(errors.begin(), errors.end(), '\n'), 5);  // header, initial, 3 passes
  const std::vector<std::string> error_rows = SplitLines(errors);
  ASSERT_EQ(error_rows.size(), 5u);
  EXPECT_EQ(error_rows[1].rfind("1,0,", 0), 0u)
      << error_rows[1];  // the initial pose: the pass's columns empty
  EXPECT_NE(error_rows[1].find(",,,,,,,"), std::string::npos) << error_rows[1];
  for (size_t i = 2; i < error_rows.size(); ++i) {
    // Every pass: its MLP error, counts and held flag; no forward search here (forward_shift_m)
    // and no ground step (ground_snapped).
    EXPECT_EQ(std::count(error_rows[i].begin(), error_rows[i].end(), ','), 12) << error_rows[i];
    const std::vector<std::string> fields = test::SplitCsvFields(error_rows[i]);
    ASSERT_GE(fields.size(), 12u) << error_rows[i];
    for (size_t c = 0; c < 10; ++c) EXPECT_FALSE(fields[c].empty()) << c << ": " << error_rows[i];
    EXPECT_TRUE(fields[10].empty()) << error_rows[i];
    EXPECT_TRUE(fields[11].empty()) << error_rows[i];
  }

  // evaluate on two frames, MLP only, then the same perturbations again.
  const std::string eval = "evaluate --set eval.dataset=" + dir / "data" +
                           " --set eval.map=" + dir / "map.pcd" +
                           " --set eval.frame_count=2 --set eval.modes=[mlp] --set eval.overlays=1"
                           " --set localizer.resize_scale=1 --set localizer.models=[" +
                           std::string(LHMAP_SOURCE_DIR) + "/models/posenet_cpu.ckpt] --quiet";
  r = RunCli(eval + " --out-dir " + dir / "e1");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("| mlp | 3 |"), std::string::npos) << r.out;
  for (const char* f : {"report.md", "report.json", "perturbations.csv", "mlp_errors.csv",
                        "cdf_translation.png", "eval.yaml"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "e1" + "/" + f)) << f;
  }
  EXPECT_NO_THROW(nlohmann::json::parse(ReadTextFile(dir / "e1/report.json")));
  r = RunCli(eval + " --perturbations " + dir / "e1/perturbations.csv --out-dir " + dir / "e2");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(ReadTextFile(dir / "e1/mlp_errors.csv"), ReadTextFile(dir / "e2/mlp_errors.csv"));

  // CMRNet's test_RT format: every frame starts at its row's translation norm and Euler angle.
  const double rows[2][7] = {{0, -0.67, -0.70, -1.13, -0.084, -0.017, -0.157},
                             {1, 1.21, 0.35, 0.92, 0.12, -0.07, 0.03}};
  std::string rt = "id,tx,ty,tz,rx,ry,rz\r\n";
  for (const auto& row : rows) {
    char line[256];
    std::snprintf(line, sizeof(line), "%.0f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\r\n", row[0],
                  row[1], row[2], row[3], row[4], row[5], row[6]);
    rt += line;
  }
  test::WriteText(dir / "test_RT_seq00_10.00_2.00.csv", rt);
  r = RunCli(eval + " --perturbations " + dir / "test_RT_seq00_10.00_2.00.csv --out-dir " +
             dir / "e3");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json report = nlohmann::json::parse(ReadTextFile(dir / "e3/report.json"));
  EXPECT_EQ(report["perturbations_source"].get<std::string>(),
            "read from " + dir / "test_RT_seq00_10.00_2.00.csv");
  EXPECT_NE(ReadTextFile(dir / "e3/report.md").find("test_RT_seq00_10.00_2.00.csv"),
            std::string::npos);
  constexpr double kPrintedError = 1e-6;  // the errors CSV prints 6 decimals
  int initial_rows = 0;
  for (const std::string& line : SplitLines(ReadTextFile(dir / "e3/mlp_errors.csv"))) {
    std::vector<double> v;
    std::string spaced = line;
    std::replace(spaced.begin(), spaced.end(), ',', ' ');
    if (!ParseNumbers(spaced.substr(0, spaced.rfind(' ')), &v) || v.size() != 5 || v[1] != 0) {
      continue;
    }
    const auto& row = rows[static_cast<int>(v[0])];
    const Eigen::AngleAxisd angle(Eigen::AngleAxisd(row[6], Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(row[5], Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(row[4], Eigen::Vector3d::UnitX()));
    EXPECT_NEAR(v[2], Eigen::Vector3d(row[1], row[2], row[3]).norm(), kPrintedError) << line;
    EXPECT_NEAR(v[3], angle.angle() * 180.0 / M_PI, kPrintedError) << line;
    ++initial_rows;
  }
  EXPECT_EQ(initial_rows, 2);

  // Bad inputs: one line naming the file, line or key; no output written.
  test::WriteText(dir / "bad.csv", "frame,tx_m,ty_m,tz_m,qx,qy,qz,qw\n1,0,0,0,0,0,0\n");
  r = RunCli("localize " + common + " --perturbations " + dir / "bad.csv" + " --out " +
             dir / "p2.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("bad.csv:2: expected 8 comma-separated numbers"), std::string::npos)
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "p2.txt"));
  r = RunCli("localize " + common + " --set localizer.mode=magic --out " + dir / "p2.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("key 'localizer.mode': expected mlp, ceres or hybrid, got 'magic'"),
            std::string::npos)
      << r.out;
  r = RunCli("localize " + common + " --mode fast --out " + dir / "p2.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("--mode must be mlp, ceres or hybrid, got 'fast'"), std::string::npos)
      << r.out;
  r = RunCli("localize " + common + " --out " + dir / "errors.csv/p.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("not writable"), std::string::npos) << r.out;
  r = RunCli("localize --dataset " + dir / "data" + " --map " + dir / "missing.lhmap" +
             " --frame 0 --out " + dir / "p2.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("missing.lhmap"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "p2.txt"));

  // With an edge layer beside the map; a missing one is named and nothing is written.
  r = RunCli("make-lhmap --dataset " + dir / "data" + " --map " + dir / "map.pcd" +
             " --select edges --quiet --out " + dir / "edges.lhmap");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = RunCli("localize " + common + " --edge-map " + dir / "edges.lhmap" +
             " --frame 1 --perturb 0.5,2 --seed 3 --out " + dir / "poses_e.txt");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(ReadKittiPoses(dir / "poses_e.txt").size(), 1u);
  r = RunCli("localize " + common + " --edge-map " + dir / "missing_edges.lhmap" +
             " --frame 1 --out " + dir / "p3.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("missing_edges.lhmap"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "p3.txt"));
  r = RunCli("evaluate --set eval.dataset=" + dir / "data" + " --set eval.map=" + dir / "map.pcd" +
             " --set eval.edge_map=" + dir / "edges.lhmap" +
             " --set eval.frame_count=1 --set eval.modes=[hybrid] --set eval.overlays=0"
             " --set localizer.resize_scale=1 --set localizer.models=[" +
             std::string(LHMAP_SOURCE_DIR) + "/models/posenet_cpu.ckpt] --quiet --out-dir " +
             dir / "e3");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(ReadTextFile(dir / "e3/report.md")
                .find("the edge alignment's points from " + dir / "edges.lhmap"),
            std::string::npos);
}

// The bad-input matrix: every kind of input file missing, empty, truncated and garbage, wrong image
// sizes, NaN poses, a map with no points near the pose, out-of-range config values and an output
// folder that cannot be written. Each gives exit code 1, one line naming the file or key, and no
// output file.
TEST(Cli, BadInputMatrix) {
  test::TempDir dir;
  test::SimulateTiny(dir / "good", 2);
  ASSERT_EQ(
      RunCli("build-map --dataset " + dir / "good" + " --quiet --out " + dir / "map.pcd").exit_code,
      0);
  const std::string model = std::string(LHMAP_SOURCE_DIR) + "/models/posenet_cpu.ckpt";
  const std::string seq = "/sequences/00/";
  // A fresh copy of the good dataset, for one corruption.
  auto copy = [&](const std::string& name) {
    std::filesystem::copy(dir / "good", dir / name, std::filesystem::copy_options::recursive);
    return dir / name;
  };
  auto truncate = [](const std::string& path) {
    const std::string bytes = ReadTextFile(path);
    test::WriteText(path, bytes.substr(0, bytes.size() / 2 + 1));
  };
  const std::string map_bytes = ReadTextFile(dir / "map.pcd");
  test::WriteText(dir / "empty", "");
  test::WriteText(dir / "garbage", "\x7f\x01 this is not any lhmap file \xff\xfe\n,,,\n");
  test::WriteText(dir / "truncated.pcd", map_bytes.substr(0, map_bytes.size() / 2 + 3));
  ASSERT_EQ(RunCli("make-lhmap --dataset " + dir / "good" + " --map " + dir / "map.pcd" +
                   " --select random --points-per-frame 200 --quiet --out " + dir / "good.lhmap")
                .exit_code,
            0);
  const std::string lhmap_bytes = ReadTextFile(dir / "good.lhmap");
  test::WriteText(dir / "truncated.lhmap", lhmap_bytes.substr(0, lhmap_bytes.size() - 9));
  const std::string model_bytes = ReadTextFile(model);
  test::WriteText(dir / "truncated.ckpt", model_bytes.substr(0, model_bytes.size() / 3));
  std::string damaged_model = model_bytes;
  damaged_model[damaged_model.size() / 2] ^= 0x20;  // one flipped bit inside the weights
  test::WriteText(dir / "damaged.ckpt", damaged_model);
  test::WriteText(dir / "truncated.csv", "frame,tx_m,ty_m,tz_m,qx,qy,qz,qw\n0,0.1,0.2");

  struct Case {
    std::string what, args, expected, output;
  };
  const std::string out = dir / "o/poses.txt";
  auto localize = [&](const std::string& dataset, const std::string& extra, int frame = 0) {
    return "localize --dataset " + dataset + " --frame " + std::to_string(frame) +
           " --perturb 0.2,1 --quiet --set localizer.resize_scale=1 --set localizer.models=[" +
           model + "] " + extra + " --out " + out;
  };

  const std::string good_map = " --map " + dir / "map.pcd";
  std::vector<Case> cases;
  // calib.txt, poses, images and scans of the sequence.
  for (const std::string kind : {"missing", "empty", "truncated", "garbage"}) {
    const std::string d = copy("calib_" + kind);
    if (kind == "missing") std::filesystem::remove(d + seq + "calib.txt");
    if (kind == "empty") test::WriteText(d + seq + "calib.txt", "");
    if (kind == "truncated") truncate(d + seq + "calib.txt");
    if (kind == "garbage") test::WriteText(d + seq + "calib.txt", "P0: 1 2 x\n");
    cases.push_back({"calib " + kind, localize(d, good_map), "calib.txt", out});
  }
  for (const std::string kind : {"empty", "truncated", "garbage", "nan"}) {
    const std::string d = copy("poses_" + kind);
    const std::string poses = d + "/poses/00.txt";
    if (kind == "empty") test::WriteText(poses, "");
    if (kind == "truncated") truncate(poses);
    if (kind == "garbage") test::WriteText(poses, "hello\nworld\n");
    if (kind == "nan")
      test::WriteText(poses, "nan 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n");
    cases.push_back({"poses " + kind, localize(d, good_map), "00.txt", out});
  }
  {
    const std::string d = copy("poses_missing");
    std::filesystem::remove(d + "/poses/00.txt");
    cases.push_back({"poses missing", localize(d, good_map), "no ground-truth poses", out});
  }
  {
    const std::string d = copy("image_size");
    cv::imwrite(d + seq + "image_2/000001.png", cv::Mat(20, 30, CV_8UC3, cv::Scalar(1, 2, 3)));
    cases.push_back({"image of another size", localize(d, good_map, 1), "000001.png", out});
    const std::string g = copy("image_garbage");
    test::WriteText(g + seq + "image_2/000000.png", "not a png");
    cases.push_back({"garbage image", localize(g, good_map), "000000.png", out});
  }
  for (const std::string kind : {"truncated", "garbage"}) {
    const std::string d = copy("scan_" + kind);
    const std::string scan = d + seq + "velodyne/000001.bin";
    if (kind == "truncated") truncate(scan);
    if (kind == "garbage") test::WriteText(scan, std::string(32, '\xff'));  // NaN floats
    cases.push_back({"scan " + kind,
                     "build-map --dataset " + d + " --quiet --out " + dir / "o/map.pcd",
                     "000001.bin", dir / "o/map.pcd"});
  }
  // Maps, LHMaps, checkpoints and perturbation files.
  const std::string good = dir / "good";
  for (const auto& [name, path] :
       std::vector<std::pair<std::string, std::string>>{{"missing", dir / "nothing.pcd"},
                                                        {"empty", dir / "empty"},
                                                        {"truncated", dir / "truncated.pcd"},
                                                        {"garbage", dir / "garbage"}}) {
    cases.push_back({"map " + name, localize(good, " --map " + path), path, out});
  }
  for (const auto& [name, path] : std::vector<std::pair<std::string, std::string>>{
           {"missing", dir / "nothing.lhmap"}, {"truncated", dir / "truncated.lhmap"}}) {
    cases.push_back({"lhmap " + name, localize(good, " --map " + path), path, out});
  }
  test::WriteText(dir / "garbage.lhmap", "LHMAP\0v1 garbage");
  test::WriteText(dir / "empty.lhmap", "");
  cases.push_back(
      {"lhmap garbage", localize(good, " --map " + dir / "garbage.lhmap"), "garbage.lhmap", out});
  cases.push_back(
      {"lhmap empty", localize(good, " --map " + dir / "empty.lhmap"), "empty.lhmap", out});
  for (const auto& [name, path] :
       std::vector<std::pair<std::string, std::string>>{{"missing", dir / "nothing.ckpt"},
                                                        {"empty", dir / "empty"},
                                                        {"truncated", dir / "truncated.ckpt"},
                                                        {"damaged", dir / "damaged.ckpt"},
                                                        {"garbage", dir / "garbage"}}) {
    cases.push_back({"checkpoint " + name,
                     localize(good, good_map + " --set localizer.models=[" + path + "]"), path,
                     out});
  }
  for (const auto& [name, path] :
       std::vector<std::pair<std::string, std::string>>{{"missing", dir / "nothing.csv"},
                                                        {"empty", dir / "empty"},
                                                        {"truncated", dir / "truncated.csv"},
                                                        {"garbage", dir / "garbage"}}) {
    cases.push_back({"perturbations " + name, localize(good, good_map + " --perturbations " + path),
                     path, out});
  }
  // Configs.
  test::WriteText(dir / "garbage.yaml", "localizer: [unclosed\n");
  test::WriteText(dir / "unknown.yaml", "localizer:\n  passes: 3\n  pases: 2\n");
  cases.push_back({"config missing", localize(good, good_map + " --config " + dir / "no.yaml"),
                   "no.yaml", out});
  cases.push_back({"config garbage", localize(good, good_map + " --config " + dir / "garbage.yaml"),
                   "garbage.yaml", out});
  cases.push_back({"config unknown key",
                   localize(good, good_map + " --config " + dir / "unknown.yaml"),
                   "localizer.pases", out});
  cases.push_back({"config out of range", localize(good, good_map + " --set localizer.passes=0"),
                   "localizer.passes", out});
  cases.push_back({"config out of range (refiner)",
                   localize(good, good_map + " --set refiner.loss_scale_px=-1"),
                   "refiner.loss_scale_px", out});
  cases.push_back({"evaluate without a map",
                   "evaluate --set eval.dataset=" + good + " --out-dir " + dir / "o/eval",
                   "eval.map", dir / "o/eval/report.json"});
  // A map with no points near the pose, and an output folder that cannot be written.
  PointMap far;
  far.points = {Eigen::Vector3f(1e5f, 1e5f, 0.0f), Eigen::Vector3f(1e5f, 1e5f, 1.0f)};
  far.intensity = {0.0f, 0.0f};
  WritePcd(dir / "far.pcd", far);
  cases.push_back({"no map near the pose", localize(good, " --map " + dir / "far.pcd"),
                   "no map near this pose", out});
  test::WriteText(dir / "a_file", "x");
  cases.push_back(
      {"output folder not writable",
       "localize --dataset " + good + good_map + " --frame 0 --out " + dir / "a_file/poses.txt",
       "not writable", dir / "a_file/poses.txt"});

  for (const Case& c : cases) {
    SCOPED_TRACE(c.what + ": lhmap " + c.args);
    const CliRun r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 1) << r.out;
    EXPECT_NE(r.out.find(c.expected), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;  // one line
    EXPECT_EQ(r.out.rfind("lhmap: error: ", 0), 0u) << r.out;
    EXPECT_FALSE(std::filesystem::exists(c.output)) << c.output;
  }
}

}  // namespace
}  // namespace lhmap
