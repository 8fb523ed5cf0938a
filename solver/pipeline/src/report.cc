#include "lhmap/pipeline/report.h"

#include <nlohmann/json.hpp>

#include "format.h"
#include "lhmap/core/enum_names.h"
#include "lhmap/core/io.h"

namespace lhmap::pipeline {
namespace {

constexpr const char* kCovarianceIntro =
    "NEES: each flagged frame's error against its reported covariance, e^T C^-1 e in the tangent "
    "of docs/conventions.md (6 degrees of freedom). A median above the consistent one means "
    "covariances that claim more than the estimates hold; per frame in *_covariances.csv.";

bool IsSameFramesRun(const EvalRun& run) {
  return run.name.find("same frames") != std::string::npos;
}

std::string ErrorRow(const std::string& run, const std::string& iteration, const PassStats& s) {
  return "| " + run + " | " + iteration + " | " + Format("%.3f", s.mean_t_m) + " | " +
         Format("%.3f", s.median_t_m) + " | " + Format("%.3f", s.mean_r_deg) + " | " +
         Format("%.3f", s.median_r_deg) + " | " + Format("%.1f%%", 100 * s.failure_4m) + " | " +
         Format("%.1f%%", 100 * s.failure_3m) + " |\n";
}

// Errors per pass, with the last pass before its edge alignment where one ran.
std::string ErrorTable(const std::vector<EvalRun>& runs) {
  std::string table =
      "| run | iteration | mean transl. (m) | median transl. (m) | mean rot. (deg) | median rot. "
      "(deg) | fail > 4 m | fail > 3 m |\n|---|---|---|---|---|---|---|---|\n";
  for (const EvalRun& run : runs) {
    for (size_t pass = 0; pass < run.passes.size(); ++pass) {
      if (pass + 1 == run.passes.size() && pass > 0 && run.has_edge_alignment) {
        table += ErrorRow(run.name, std::to_string(pass) + ", before edge alignment",
                          run.before_edge_alignment);
      }
      table += ErrorRow(run.name, pass == 0 ? std::string("initial") : std::to_string(pass),
                        run.passes[pass]);
    }
  }
  return table;
}

std::string TimingTable(const std::vector<EvalRun>& runs) {
  std::string timing =
      "| run | frames | map points | pre-processing (ms) | network (ms) | solver (ms) | total (ms) "
      "| success |\n|---|---|---|---|---|---|---|---|\n";
  auto q = [](const Quantiles& x) {
    return Format("%.1f", x.median) + " / " + Format("%.1f", x.p95);
  };
  for (const EvalRun& run : runs) {
    if (IsSameFramesRun(run)) continue;
    timing += "| " + run.name + " | " + std::to_string(run.frames.size()) + " | " +
              std::to_string(run.map_points) + " | " + q(run.preprocess_ms) + " | " +
              q(run.network_ms) + " | " + q(run.solver_ms) + " | " + q(run.total_ms) + " | " +
              Format("%.1f%%", 100 * run.success_rate) + " |\n";
  }
  return timing;
}

// A sentence per run with edge alignment, one per run with the ground step, and one per run with
// frames not flagged successful (how many per status), below the timing table.
std::string StageNotes(const std::vector<EvalRun>& runs) {
  std::string note;
  // A sentence after those before it, one space apart.
  auto add = [&note](const std::string& sentence) { note += (note.empty() ? "" : " ") + sentence; };
  for (const EvalRun& run : runs) {
    if (!run.has_edge_alignment || IsSameFramesRun(run)) continue;
    add(run.name + ": edge alignment (in the solver time) " +
        Format("%.1f", run.edge_alignment_ms.median) + " / " +
        Format("%.1f", run.edge_alignment_ms.p95) + " ms; it moved the estimate in " +
        Format("%.1f%%", 100 * run.edge_aligned_rate) + " of the frames.");
  }
  for (const EvalRun& run : runs) {
    if (!run.has_ground || IsSameFramesRun(run)) continue;
    add(run.name +
        ": the ground step set height and tilt (a solve's tilt kept within "
        "ground.tilt_tolerance_deg) from the road below the final estimate in " +
        Format("%.1f%%", 100 * run.ground_snapped_rate) + " of the frames.");
  }
  for (const EvalRun& run : runs) {
    if (run.not_flagged.empty()) continue;
    std::string counts;
    for (const auto& [status, n] : run.not_flagged) {
      counts += (counts.empty() ? "" : ", ") + std::to_string(n) + " " + EnumToString(status);
    }
    add(run.name + ": frames not flagged successful, by status (docs/localizer.md): " + counts +
        ".");
  }
  return note;
}

// Per axis, initial and last pass: which directions the localizer corrects.
std::string AxesTable(const std::vector<EvalRun>& runs) {
  std::string axes =
      "| run | iteration | median abs t_x right (m) | t_y down (m) | t_z forward (m) | r_x pitch "
      "(deg) | r_y yaw (deg) | r_z roll (deg) |\n|---|---|---|---|---|---|---|---|\n";
  for (const EvalRun& run : runs) {
    for (size_t pass : {size_t{0}, run.passes.size() - 1}) {
      const PassStats& s = run.passes[pass];
      axes += "| " + run.name + " | " +
              (pass == 0 ? std::string("initial") : std::to_string(pass)) + " | " +
              Format("%.3f", s.median_abs_t_m[0]) + " | " + Format("%.3f", s.median_abs_t_m[1]) +
              " | " + Format("%.3f", s.median_abs_t_m[2]) + " | " +
              Format("%.2f", s.median_abs_r_deg[0]) + " | " +
              Format("%.2f", s.median_abs_r_deg[1]) + " | " +
              Format("%.2f", s.median_abs_r_deg[2]) + " |\n";
    }
  }
  return axes;
}

// Per run: how well the covariances of the frames flagged successful describe their errors.
std::string CovarianceTable(const std::vector<EvalRun>& runs) {
  std::string table =
      "| run | flagged frames with a covariance | median NEES (" + Format("%.2f", kNeesMedian) +
      " if consistent) | within the 95% bound (95% if consistent) |\n|---|---|---|---|\n";
  for (const EvalRun& run : runs) {
    if (IsSameFramesRun(run)) continue;
    const CovarianceConsistency& c = run.covariance;
    table += "| " + run.name + " | " + std::to_string(c.frames) + " | " +
             (c.frames > 0 ? Format("%.2f", c.median_nees) : std::string("-")) + " | " +
             (c.frames > 0 ? Format("%.1f%%", 100 * c.within_95) : std::string("-")) + " |\n";
  }
  return table;
}

// A Markdown table as an HTML one (the header row as <th>).
std::string HtmlTable(const std::string& markdown_table) {
  std::string html = "<table border=\"1\" cellpadding=\"4\">\n";
  size_t row = 0;
  for (const std::string& line : SplitLines(markdown_table)) {
    if (line.empty() || line.rfind("|---", 0) == 0) continue;
    const char* cell = row++ == 0 ? "th" : "td";
    html += "<tr>";
    size_t a = 1;
    while (a < line.size()) {
      const size_t b = line.find('|', a);
      if (b == std::string::npos) break;
      html += std::string("<") + cell + ">" + line.substr(a + 1, b - a - 2) + "</" + cell + ">";
      a = b + 1;
    }
    html += "</tr>\n";
  }
  return html + "</table>\n";
}

std::string MarkdownReport(const ReportContext& c, const EvalReport& r) {
  std::string md =
      "# lhmap evaluation\n\n" + c.intro + "\n\n## Errors\n\n" + r.table_markdown +
      "\n## Errors per axis (camera frame)\n\n" + r.axes_markdown + "\n## Time per stage\n\n" +
      r.timing_markdown + (r.stage_notes.empty() ? "" : "\n" + r.stage_notes + "\n") +
      "\n## Covariance consistency\n\n" + kCovarianceIntro + "\n\n" + r.covariance_markdown +
      "\n## Error CDFs\n\n![translation](cdf_translation.png)\n"
      "![rotation](cdf_rotation.png)\n\n## Overlays (ground truth, initial, "
      "estimate)\n\n";
  for (const std::string& f : c.overlay_files) md += "![" + f + "](" + f + ")\n";
  return md;
}

std::string HtmlReport(const ReportContext& c, const EvalReport& r) {
  std::string html =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>lhmap "
      "evaluation</title></head><body>\n<h1>lhmap evaluation</h1>\n<p>" +
      c.intro + "</p>\n<h2>Errors</h2>\n" + HtmlTable(r.table_markdown) +
      "<h2>Errors per axis (camera frame)</h2>\n" + HtmlTable(r.axes_markdown) +
      "<h2>Time per stage</h2>\n" + HtmlTable(r.timing_markdown) +
      (r.stage_notes.empty() ? "" : "<p>" + r.stage_notes + "</p>\n") +
      "<h2>Covariance consistency</h2>\n<p>" + kCovarianceIntro + "</p>\n" +
      HtmlTable(r.covariance_markdown) +
      "<h2>Error CDFs</h2>\n<img src=\"cdf_translation.png\"> <img "
      "src=\"cdf_rotation.png\">\n<h2>Overlays (ground truth, initial, "
      "estimate)</h2>\n";
  for (const std::string& f : c.overlay_files) html += "<p><img src=\"" + f + "\"></p>\n";
  return html + "</body></html>\n";
}

nlohmann::ordered_json PassStatsJson(const PassStats& s) {
  return {{"frames", s.frames},
          {"mean_translation_m", s.mean_t_m},
          {"median_translation_m", s.median_t_m},
          {"mean_rotation_deg", s.mean_r_deg},
          {"median_rotation_deg", s.median_r_deg},
          {"failure_rate_4m", s.failure_4m},
          {"failure_rate_3m", s.failure_3m},
          {"median_abs_translation_m_xyz", s.median_abs_t_m},
          {"median_abs_rotation_deg_xyz", s.median_abs_r_deg}};
}

nlohmann::ordered_json QuantilesJson(const Quantiles& q) {
  return {{"median", q.median}, {"p95", q.p95}};
}

nlohmann::ordered_json RunJson(const EvalRun& run) {
  nlohmann::ordered_json j = {{"name", run.name},
                              {"mode", EnumToString(run.mode)},
                              {"map", run.map_path},
                              {"map_points", run.map_points},
                              {"map_bytes", run.map_points * 16},  // float32 x y z intensity
                              {"frames", run.frames.size()},
                              {"success_rate", run.success_rate},
                              {"edge_aligned_rate", run.edge_aligned_rate},
                              {"edge_alignment_ms", QuantilesJson(run.edge_alignment_ms)},
                              {"time_ms",
                               {{"preprocess", QuantilesJson(run.preprocess_ms)},
                                {"network", QuantilesJson(run.network_ms)},
                                {"solver", QuantilesJson(run.solver_ms)},
                                {"total", QuantilesJson(run.total_ms)}}}};
  nlohmann::ordered_json& iterations = j["iterations"] = nlohmann::ordered_json::array();
  for (const PassStats& s : run.passes) iterations.push_back(PassStatsJson(s));
  if (run.has_edge_alignment) j["before_edge_alignment"] = PassStatsJson(run.before_edge_alignment);
  if (run.has_ground) j["ground_snapped_rate"] = run.ground_snapped_rate;
  nlohmann::ordered_json& not_flagged = j["not_flagged"] = nlohmann::ordered_json::object();
  for (const auto& [status, n] : run.not_flagged) not_flagged[EnumToString(status)] = n;
  j["covariance"] = {{"flagged_frames", run.covariance.frames},
                     {"median_nees", run.covariance.median_nees},
                     {"within_95", run.covariance.within_95}};
  return j;
}

}  // namespace

void RenderTables(EvalReport* report) {
  report->table_markdown = ErrorTable(report->runs);
  report->timing_markdown = TimingTable(report->runs);
  report->stage_notes = StageNotes(report->runs);
  report->axes_markdown = AxesTable(report->runs);
  report->covariance_markdown = CovarianceTable(report->runs);
}

void WriteReport(const std::string& out_dir, const std::string& format, const ReportContext& c,
                 EvalReport* report) {
  const bool markdown = format == "markdown";
  report->report_path = out_dir + (markdown ? "/report.md" : "/report.html");
  WriteTextFileAtomically(report->report_path,
                          markdown ? MarkdownReport(c, *report) : HtmlReport(c, *report));
}

void WriteJsonReport(const std::string& out_dir, const ReportContext& c, EvalReport* report) {
  nlohmann::ordered_json j = {{"sequence", c.sequence},
                              {"dataset", c.dataset},
                              {"perturbations", report->perturbations_path},
                              {"perturbations_source", report->perturbations_source},
                              {"frames", c.frames},
                              {"passes", c.passes}};
  nlohmann::ordered_json& runs = j["runs"] = nlohmann::ordered_json::array();
  for (const EvalRun& run : report->runs) runs.push_back(RunJson(run));
  report->json_path = out_dir + "/report.json";
  // Non-finite numbers become null; invalid UTF-8 in a path is replaced, not an exception.
  WriteTextFileAtomically(
      report->json_path,
      j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n");
}

}  // namespace lhmap::pipeline
