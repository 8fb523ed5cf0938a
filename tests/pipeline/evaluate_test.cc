// The evaluation protocol without LibTorch: statistics of known errors, the localizer's YAML
// sections, and a whole Evaluate run with a scripted network (fake_network.h) writing its report
// files, reproduced from its perturbation file.
#include "lhmap/pipeline/evaluate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "fake_network.h"
#include "lhmap/core/io.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/pipeline/frames.h"
#include "lhmap/pipeline/localizer_config.h"
#include "lhmap/pipeline/report.h"
#include "lhmap/pipeline/statistics.h"
#include "test_util.h"

namespace lhmap::pipeline {
namespace {

// Per-axis statistics from known errors: err = est * gt^-1 in the camera frame.
TEST(PassStatsTest, PerAxisMediansOfKnownErrors) {
  const Rigid3d gt(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(4, -1, 7));
  std::vector<FrameRun> runs;
  const double k = M_PI / 180.0;
  // Three frames: the initial error along x (right) and a yaw; after the pass, along z (forward)
  // and a roll, with magnitudes 1, 2, 3 (medians 2).
  for (double m : {1.0, -2.0, 3.0}) {
    FrameRun r;
    r.gt_cam_from_map = gt;
    r.init_cam_from_map =
        Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(m * k, Eigen::Vector3d::UnitY())),
                Eigen::Vector3d(m, 0, 0)) *
        gt;
    PassResult pass;
    pass.cam_from_map =
        Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * m * k, Eigen::Vector3d::UnitZ())),
                Eigen::Vector3d(0, 0, 0.1 * m)) *
        gt;
    r.result.passes.push_back(pass);
    runs.push_back(r);
  }
  constexpr double kTol = 1e-9;
  const PassStats initial = ComputePassStats(runs, 0), after = ComputePassStats(runs, 1);
  EXPECT_NEAR(initial.median_abs_t_m[0], 2.0, kTol);
  EXPECT_NEAR(initial.median_abs_t_m[1], 0.0, kTol);
  EXPECT_NEAR(initial.median_abs_t_m[2], 0.0, kTol);
  EXPECT_NEAR(initial.median_abs_r_deg[0], 0.0, kTol);
  EXPECT_NEAR(initial.median_abs_r_deg[1], 2.0, 1e-7);
  EXPECT_NEAR(initial.median_abs_r_deg[2], 0.0, kTol);
  EXPECT_NEAR(after.median_abs_t_m[2], 0.2, kTol);
  EXPECT_NEAR(after.median_abs_t_m[0], 0.0, kTol);
  EXPECT_NEAR(after.median_abs_r_deg[2], 0.2, 1e-7);
  EXPECT_NEAR(after.median_abs_r_deg[1], 0.0, kTol);
}

// The errors CSV's ground_snapped column: empty where the ground step did not run after the
// pass, 1 where it snapped the estimate, 0 where it found no road plane.
TEST(ErrorsCsvTest, TheGroundColumnSaysWhereTheGroundStepRan) {
  test::TempDir dir;
  std::vector<FrameRun> runs;
  for (const bool snapped : {true, false}) {
    FrameRun r;
    r.frame = runs.size();
    PassResult first, last;
    last.ground_ran = true;
    last.ground_snapped = snapped;
    r.result.passes = {first, last};
    runs.push_back(r);
  }
  WriteErrorsCsv(dir / "errors.csv", runs);
  const std::vector<std::string> rows = SplitLines(ReadTextFile(dir / "errors.csv"));
  ASSERT_EQ(rows.size(), 7u);  // the header, then per frame the initial pose and two passes
  const std::vector<std::string> header = test::SplitCsvFields(rows[0]);
  const auto column = std::find(header.begin(), header.end(), "ground_snapped") - header.begin();
  ASSERT_LT(column, static_cast<std::ptrdiff_t>(header.size())) << rows[0];
  // Frame 0: the initial pose, pass 1 (no ground step), pass 2 (snapped); frame 1 the same, its
  // pass 2 with no plane.
  const std::vector<std::string> expected = {"", "", "1", "", "", "0"};
  for (size_t i = 0; i < expected.size(); ++i) {
    const std::vector<std::string> fields = test::SplitCsvFields(rows[i + 1]);
    ASSERT_EQ(fields.size(), header.size()) << rows[i + 1];
    EXPECT_EQ(fields[column], expected[i]) << rows[i + 1];
  }
}

// The NEES of known errors against known covariances, which frames the consistency counts, and
// the covariances CSV.
TEST(CovarianceConsistencyTest, NeesOfKnownErrorsAndCovariances) {
  const Rigid3d gt(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(4, -1, 7));
  constexpr double kSigmaT = 0.2, kSigmaR = 0.01;  // m, rad
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << kSigmaR * kSigmaR, kSigmaR * kSigmaR, kSigmaR * kSigmaR, kSigmaT * kSigmaT,
      kSigmaT * kSigmaT, kSigmaT * kSigmaT;
  // Errors of 1, 2 and 3 sigma along the forward axis plus 1 sigma of pitch: NEES 2, 5 and 10;
  // a fourth frame of 4 sigma (NEES 17) not flagged successful, a fifth flagged but stopped (a
  // zero covariance).
  std::vector<FrameRun> runs;
  for (const double k : {1.0, 2.0, 3.0, 4.0, 0.0}) {
    FrameRun r;
    r.frame = runs.size();
    r.gt_cam_from_map = gt;
    r.result.cam_from_map =
        Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(kSigmaR, Eigen::Vector3d::UnitX())),
                Eigen::Vector3d(0, 0, k * kSigmaT)) *
        gt;
    r.result.covariance = k > 0.0 ? cov : Matrix6d::Zero();
    r.result.success = k != 4.0;
    r.result.status = k == 4.0 ? LocalizationStatus::kLowInliers : LocalizationStatus::kOk;
    runs.push_back(r);
  }
  constexpr double kTol = 1e-9;
  EXPECT_NEAR(FrameNees(runs[1]), 5.0, kTol);
  EXPECT_NEAR(FrameNees(runs[3]), 17.0, kTol);
  EXPECT_TRUE(std::isnan(FrameNees(runs[4])));
  const CovarianceConsistency c = ComputeCovarianceConsistency(runs);
  EXPECT_EQ(c.frames, 3);
  EXPECT_NEAR(c.median_nees, 5.0, kTol);
  EXPECT_NEAR(c.within_95, 1.0, kTol);  // 10 <= 12.59; the 17 is not flagged

  test::TempDir dir;
  WriteCovariancesCsv(dir / "cov.csv", runs);
  const std::vector<std::string> rows = SplitLines(ReadTextFile(dir / "cov.csv"));
  ASSERT_EQ(rows.size(), 6u);
  const std::vector<std::string> header = test::SplitCsvFields(rows[0]);
  ASSERT_EQ(header.size(), 40u);
  EXPECT_EQ(header[3], "nees");
  EXPECT_EQ(header[4], "c00");
  EXPECT_EQ(header[39], "c55");
  const std::vector<std::string> low = test::SplitCsvFields(rows[4]);
  ASSERT_EQ(low.size(), 40u);
  EXPECT_EQ(low[1], "low_inliers");
  EXPECT_EQ(low[2], "0");
  EXPECT_NEAR(std::stod(low[3]), 17.0, 1e-3);
  EXPECT_NEAR(std::stod(low[4 + 21]), kSigmaT * kSigmaT, 1e-12);  // c33
  EXPECT_EQ(std::stod(low[4 + 22]), 0.0);                         // c34
  const std::vector<std::string> stopped = test::SplitCsvFields(rows[5]);
  ASSERT_EQ(stopped.size(), 40u);
  EXPECT_EQ(stopped[3], "");
}

// The frames not flagged successful are counted per status, in EnumNames' order, statuses no
// frame has left out (a flagged frame never counts, whatever its status); the report's note names
// them per run.
TEST(NotFlaggedByStatusTest, CountsTheFailedFramesPerStatus) {
  std::vector<FrameRun> frames(6);
  const LocalizationStatus statuses[] = {
      LocalizationStatus::kOk,         LocalizationStatus::kForwardSearchAtEnd,
      LocalizationStatus::kLowInliers, LocalizationStatus::kOk,
      LocalizationStatus::kLowInliers, LocalizationStatus::kLowInliers};
  for (size_t k = 0; k < frames.size(); ++k) {
    frames[k].result.status = statuses[k];
    frames[k].result.success = k == 0 || k == 3 || k == 5;  // 5: flagged, so not counted
  }
  const std::vector<std::pair<LocalizationStatus, int>> expected = {
      {LocalizationStatus::kLowInliers, 2}, {LocalizationStatus::kForwardSearchAtEnd, 1}};
  EXPECT_EQ(NotFlaggedByStatus(frames), expected);
  EXPECT_TRUE(NotFlaggedByStatus({frames[0], frames[3]}).empty());

  EvalReport report;
  EvalRun run;
  run.name = "hybrid";
  run.passes.resize(2);
  run.frames = frames;
  run.not_flagged = NotFlaggedByStatus(frames);
  report.runs.push_back(run);
  RenderTables(&report);
  EXPECT_NE(report.stage_notes.find("hybrid: frames not flagged successful, by status "
                                    "(docs/localizer.md): 2 low_inliers, 1 forward_search_at_end."),
            std::string::npos)
      << report.stage_notes;
  report.runs[0].not_flagged.clear();
  RenderTables(&report);
  EXPECT_EQ(report.stage_notes, "");
}

TEST(LocalizerConfigTest, ModesAreReadAndWrittenByName) {
  Config config = Config::FromString(
      "localizer: {mode: ceres, passes: 2}\nrefiner: {max_iterations: 7}\neval: {modes: [mlp, "
      "hybrid]}\n",
      "l.yaml");
  LocalizerOptions o;
  LoadLocalizerSections(config, &o);
  EvalOptions e;
  e.map = "m.pcd";
  config.Load("eval", &e);
  EXPECT_EQ(o.mode, LocalizerMode::kCeres);
  EXPECT_EQ(o.passes, 2);
  EXPECT_EQ(o.refiner.max_iterations, 7);
  EXPECT_EQ(e.modes, (std::vector<LocalizerMode>{LocalizerMode::kMlp, LocalizerMode::kHybrid}));
  Config effective;
  StoreLocalizerSections(o, &effective);
  effective.Store("eval", e);
  const std::string yaml = effective.ToYaml();
  EXPECT_NE(yaml.find("mode: ceres"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("[mlp, hybrid]"), std::string::npos) << yaml;
  // An unknown mode names the file, the key and the choices.
  Config bad = Config::FromString("localizer:\n  mode: magic\n", "bad.yaml");
  try {
    LoadLocalizerSections(bad, &o);
    FAIL() << "no error";
  } catch (const ConfigError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("bad.yaml:2"), std::string::npos) << what;
    EXPECT_NE(what.find("'localizer.mode': expected mlp, ceres or hybrid, got 'magic'"),
              std::string::npos)
        << what;
  }
  Config bad_list = Config::FromString("eval: {map: m.pcd, modes: [mlp, fast]}\n", "e.yaml");
  EXPECT_THROW(bad_list.Load("eval", &e), ConfigError);
}

// Each `lhmap localize` config holds the localizer settings of the evaluation config that measured
// them, so that a user's localize run gets what the evaluation reports: the sections the localizer
// reads, loaded from each file, write back the same.
TEST(LocalizerConfigTest, TheLocalizeConfigsHoldTheirEvaluationsSettings) {
  const std::string configs = std::string(LHMAP_SOURCE_DIR) + "/configs/";
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"localize_kitti.yaml", "eval/kitti.yaml"},
      {"localize_kitti_tracking.yaml", "eval/kitti_tracking.yaml"},
      {"localize.yaml", "eval/demo.yaml"}};
  auto localizer_yaml = [&](const std::string& name) {
    Config config = Config::FromFile(configs + name);
    LocalizerOptions o;
    LoadLocalizerSections(config, &o);
    Config sections;
    StoreLocalizerSections(o, &sections);
    return sections.ToYaml();
  };
  for (const auto& [localize, eval] : pairs) {
    EXPECT_EQ(localizer_yaml(localize), localizer_yaml(eval)) << localize << " against " << eval;
  }
}

// Every model a shipped localize or eval config names is in the repository (paths are relative to
// its root, where the README's commands run), and the real-frame configs name the models
// fine-tuned for their start (docs/training.md): a config that lost its model would fail only
// when a user runs it.
TEST(LocalizerConfigTest, TheShippedConfigsNameModelsThatShip) {
  namespace fs = std::filesystem;
  const fs::path root(LHMAP_SOURCE_DIR);
  auto models_of = [&](const fs::path& path) {
    Config config = Config::FromFile(path.string());
    LocalizerOptions o;
    LoadLocalizerSections(config, &o);
    return o.models;
  };
  int checked = 0;
  for (const fs::path& folder : {root / "configs", root / "configs" / "eval"}) {
    for (const fs::directory_entry& e : fs::directory_iterator(folder)) {
      if (e.path().extension() != ".yaml") continue;
      const std::string name = e.path().filename().string();
      if (folder == root / "configs" && name.rfind("localize", 0) != 0) continue;
      for (const std::string& model : models_of(e.path())) {
        EXPECT_TRUE(fs::is_regular_file(root / model)) << e.path() << " names " << model;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 10);
  EXPECT_EQ(models_of(root / "configs/localize_kitti.yaml"),
            std::vector<std::string>{"models/posenet_kitti.ckpt"});
  EXPECT_EQ(models_of(root / "configs/localize_kitti_tracking.yaml"),
            std::vector<std::string>{"models/posenet_kitti_tracking.ckpt"});
}

// The forward_search section is one of the localizer's: read, written back, and a bad value named.
TEST(LocalizerConfigTest, TheForwardSearchSectionIsReadAndWritten) {
  Config config = Config::FromString(
      "localizer: {passes: 3}\nforward_search: {before_pass: 3, step_m: 0.5, smoothing: 1}\n",
      "f.yaml");
  LocalizerOptions o;
  LoadLocalizerSections(config, &o);
  EXPECT_EQ(o.forward_search.before_pass, 3);
  EXPECT_EQ(o.forward_search.step_m, 0.5);
  EXPECT_EQ(o.forward_search.smoothing, 1);
  EXPECT_EQ(o.forward_search.range_m, ForwardSearchOptions().range_m);  // absent: the default
  Config effective;
  StoreLocalizerSections(o, &effective);
  LocalizerOptions again;
  LoadLocalizerSections(effective, &again);
  EXPECT_EQ(again.forward_search.before_pass, 3);
  EXPECT_EQ(again.forward_search.step_m, 0.5);
  Config bad = Config::FromString("forward_search:\n  step_m: -1\n", "bad.yaml");
  try {
    LoadLocalizerSections(bad, &o);
    FAIL() << "no error";
  } catch (const std::exception& error) {
    EXPECT_NE(std::string(error.what()).find("forward_search.step_m"), std::string::npos)
        << error.what();
  }
}

TEST(LocalizerConfigTest, TheGroundSectionIsReadAndWritten) {
  Config config = Config::FromString(
      "ground: {enabled: true, camera_up: [-0.02, -1.0, 0.0], height_m: 1.68}\n", "g.yaml");
  LocalizerOptions o;
  LoadLocalizerSections(config, &o);
  EXPECT_TRUE(o.ground.enabled);
  EXPECT_EQ(o.ground.camera_up, (std::vector<double>{-0.02, -1.0, 0.0}));
  EXPECT_EQ(o.ground.height_m, 1.68);
  EXPECT_FALSE(o.ground.after_every_pass);  // absent: the default
  Config effective;
  StoreLocalizerSections(o, &effective);
  LocalizerOptions again;
  LoadLocalizerSections(effective, &again);
  EXPECT_EQ(again.ground.camera_up, o.ground.camera_up);
  EXPECT_EQ(again.ground.height_m, 1.68);
  Config bad = Config::FromString("ground:\n  camera_up: [0, 0, 0]\n", "bad.yaml");
  try {
    LoadLocalizerSections(bad, &o);  // the section's own check, or the localizer's
    o.Check();
    FAIL() << "no error";
  } catch (const std::exception& error) {
    EXPECT_NE(std::string(error.what()).find("ground.camera_up"), std::string::npos)
        << error.what();
  }
}

// A whole run on a small fixture: the files a user gets, parsable, and the same errors again from
// the perturbation file it wrote.
TEST(EvaluateTest, WritesParsableReportsThatItsPerturbationFileReproduces) {
  test::TempDir dir;
  test::KittiFixtureOptions f;
  f.num_frames = 4;
  f.width = 96;
  f.height = 32;
  f.points_per_scan = 4000;
  test::WriteKittiFixture(dir.path(), f);
  const KittiSequence sequence(dir.path(), "00");
  // The map: every scan in the map frame.
  PointMap map;
  for (size_t k = 0; k < sequence.size(); ++k) {
    const Rigid3d map_from_velo = sequence.MapFromCam0(k) * sequence.calibration().cam0_from_velo;
    for (const Eigen::Vector3f& p : sequence.ReadScan(k).points) {
      map.points.push_back((map_from_velo * p.cast<double>()).cast<float>());
      map.intensity.push_back(0.5f);
    }
  }
  WritePcd(dir / "map.pcd", map);
  EvalOptions e;
  e.dataset = dir.path();
  e.map = dir / "map.pcd";
  e.full_map = dir / "map.pcd";
  e.full_map_frame_step = 2;
  e.modes = {LocalizerMode::kHybrid, LocalizerMode::kMlp};
  e.max_t_m = 0.5;
  e.max_r_deg = 1.0;
  e.overlays = 1;
  e.out_dir = dir / "eval";
  LocalizerOptions o;
  o.models = {"fake.ckpt"};
  o.resize_scale = 1.0;
  o.passes = 2;
  o.min_projected_points = 6;
  o.edge_alignment.enabled = false;
  auto log = std::make_shared<test::FakeNetworkLog>();
  const PoseNetworkSource networks =
      test::FakeNetworks(sequence.camera2(), {test::ScriptedStep()}, log);
  const EvalReport first = Evaluate(e, o, networks, false);
  // hybrid, mlp, hybrid (full map), hybrid (LHMap, same frames)
  ASSERT_EQ(first.runs.size(), 4u);
  EXPECT_EQ(first.runs[2].frames.size(), 2u);
  EXPECT_EQ(first.runs[3].name, "hybrid (LHMap, same frames)");
  for (const char* name :
       {"report.md", "report.json", "perturbations.csv", "cdf_translation.png", "cdf_rotation.png",
        "hybrid_errors.csv", "hybrid_poses.txt", "mlp_errors.csv", "hybrid__full_map_errors.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(e.out_dir + "/" + name)) << name;
  }
  const nlohmann::json j = nlohmann::json::parse(ReadTextFile(first.json_path));
  ASSERT_EQ(j["runs"].size(), 4u);
  EXPECT_EQ(j["runs"][0]["mode"], "hybrid");
  EXPECT_EQ(j["runs"][1]["mode"], "mlp");
  EXPECT_EQ(j["runs"][0]["frames"], 4);
  EXPECT_EQ(j["runs"][0]["iterations"].size(), 3u);  // initial + 2 passes
  EXPECT_EQ(j["passes"], 2);
  EXPECT_EQ(j["runs"][0]["iterations"][0]["median_abs_translation_m_xyz"].size(), 3u);
  EXPECT_GE(j["runs"][0]["time_ms"]["total"]["p95"].get<double>(),
            j["runs"][0]["time_ms"]["total"]["median"].get<double>());
  EXPECT_EQ(ReadKittiPoses(e.out_dir + "/hybrid_poses.txt").size(), 4u);
  // Every frame is flagged or counted under its status.
  for (size_t r = 0; r < first.runs.size(); ++r) {
    int counted = 0;
    for (const auto& [status, n] : j["runs"][r]["not_flagged"].items()) counted += n.get<int>();
    EXPECT_NEAR(counted + j["runs"][r]["success_rate"].get<double>() * first.runs[r].frames.size(),
                static_cast<double>(first.runs[r].frames.size()), 1e-9)
        << r;
  }
  const std::string md = ReadTextFile(first.report_path);
  EXPECT_NE(md.find(first.table_markdown), std::string::npos);
  EXPECT_NE(md.find("Errors per axis"), std::string::npos);
  // Rows: a header, a rule and, per run, one per pass and the initial poses.
  EXPECT_EQ(std::count(first.table_markdown.begin(), first.table_markdown.end(), '\n'), 2 + 4 * 3);

  EvalOptions again = e;
  again.perturbations = first.perturbations_path;
  again.seed = 999;  // ignored with a file
  again.out_dir = dir / "eval2";
  again.report = "html";
  again.overlays = 0;
  const EvalReport second = Evaluate(again, o, networks, false);
  EXPECT_EQ(ReadTextFile(e.out_dir + "/hybrid_errors.csv"),
            ReadTextFile(again.out_dir + "/hybrid_errors.csv"));
  EXPECT_EQ(first.table_markdown, second.table_markdown);
  const std::string html = ReadTextFile(again.out_dir + "/report.html");
  EXPECT_NE(html.find("<th>run</th>"), std::string::npos);
  EXPECT_NE(html.find("<td>hybrid (full map)</td>"), std::string::npos);
  EXPECT_EQ(second.perturbations_source, "read from " + first.perturbations_path);

  // The frame keys select the file's rows by position: rows 1 and 3 of the four.
  EvalOptions some = again;
  some.out_dir = dir / "eval3";
  some.modes = {LocalizerMode::kMlp};
  some.full_map.clear();
  some.first_frame = 1;
  some.frame_step = 2;
  const EvalReport third = Evaluate(some, o, networks, false);
  const std::vector<FramePerturbation> written = ReadPerturbations(third.perturbations_path);
  ASSERT_EQ(written.size(), 2u);
  EXPECT_EQ(written[0].frame, 1u);
  EXPECT_EQ(written[1].frame, 3u);
  EXPECT_EQ(third.runs.front().frames.size(), 2u);
}

}  // namespace
}  // namespace lhmap::pipeline
