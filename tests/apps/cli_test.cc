// The `lhmap` CLI as a user runs it: exit codes, one clear error line, stable output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "lhmap/core/kitti.h"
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

}  // namespace
}  // namespace lhmap
