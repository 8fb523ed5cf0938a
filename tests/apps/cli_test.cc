// The `lhmap` CLI as a user runs it: exit codes, one clear error line, stable output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "lhmap/core/kitti.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/core/point_map.h"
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
  r = RunCli("train --config " + dir / "train.yaml" + " --set network.preset=gpu");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("network.preset must be one of {paper, cpu}"), std::string::npos) << r.out;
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
  r = RunCli("make-lhmap --dataset " + dir / "data" + " --out " + dir / "t.lhmap");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("--model is required"), std::string::npos) << r.out;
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
  r = RunCli("build-map --dataset " + dir.path() + " --out /nonexistent/dir/map.pcd --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("/nonexistent/dir"), std::string::npos) << r.out;
  r = RunCli("simulate --config " + tiny + " --set sim.lidar.beams=1 --out " + dir / "x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("sim.lidar.beams must be in [2, 256], got 1"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace lhmap
