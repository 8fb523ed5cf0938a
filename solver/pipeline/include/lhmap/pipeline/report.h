// The evaluation's report files (docs/localizer.md, "Report"): the Markdown tables the CLI prints,
// a Markdown or HTML report with the CDF plots and overlays, and a JSON file with every number
// (nlohmann-json).
#pragma once

#include <string>
#include <vector>

#include "lhmap/pipeline/evaluate.h"

namespace lhmap::pipeline {

/// Fills report->table_markdown, timing_markdown, axes_markdown, stage_notes and
/// covariance_markdown from its runs.
void RenderTables(EvalReport* report);

/// What the report says beyond the runs.
struct ReportContext {
  std::string intro;                       // a paragraph: data, map, protocol
  std::vector<std::string> overlay_files;  // PNGs beside the report
  std::string sequence, dataset;
  size_t frames = 0;
  int passes = 0;
};

/// Writes report.md (format "markdown") or report.html ("html") under `out_dir` and sets
/// report->report_path; the tables must be rendered. Atomic.
void WriteReport(const std::string& out_dir, const std::string& format, const ReportContext& c,
                 EvalReport* report);
/// Writes report.json under `out_dir` and sets report->json_path. Atomic.
void WriteJsonReport(const std::string& out_dir, const ReportContext& c, EvalReport* report);

}  // namespace lhmap::pipeline
