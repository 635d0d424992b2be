// `ddtune report DIR`: one self-contained HTML page (DIR/report.html) showing
// what a study folder holds (docs/REPORT.md lists the sections and the file
// each comes from).
//
// - Everything on the page comes from the folder's own files, read with
//   read_json_file (plus the responses/*.csv trajectories that `compare`
//   writes, the journal's header line and the manifest); a missing file leaves
//   its section out. A folder holding none of them is a ConfigError.
// - Every string from a file goes through html_escape(): the files may have
//   been edited by anyone.
// - Figures are drawn by gnuplot's svg terminal, from data the report writes
//   into a private temporary folder, and inlined as <svg>; without gnuplot the
//   page says the figures are missing. Nothing on the page refers to anything
//   outside it: no scripts, no external images, fonts or style sheets.
// - The page opens with a verdict: fit to deploy or not, and why, from the
//   folder's files (the verdict objects of tune, compare, staircase,
//   rate-check and export; identify's convergence and warnings), then the
//   others of the folder and of the folders nested one level in it, whose
//   sections follow the folder's own (ids prefixed with the folder's name).
// - The page is a function of the folder apart from its generation date.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace ddtune {

/// `text` with & < > " ' written as character references, and control
/// characters other than tab and newline as U+FFFD, safe in element content and
/// in quoted attribute values.
std::string html_escape(std::string_view text);

struct ReportOptions {
  bool figures = true;     ///< draw figures with gnuplot (if installed)
  std::string date;        ///< generation date on the page; empty: now, UTC
  /// The staging folder of the output set being written into the folder
  /// (OutputSet::staging()): its files are read first, and report.html goes
  /// there. Empty: the folder as it is.
  std::filesystem::path staging = {};
};

struct ReportResult {
  std::string html;
  std::vector<std::string> sections;  ///< ids of the sections on the page, in order
  int figures = 0;                    ///< figures drawn
  int figures_missing = 0;            ///< figures that could not be drawn
  std::string verdict;                ///< the page's headline verdict, "LABEL (FILE): why"
};

/// The verdict on an identification.json: whether identified_robot.json is fit
/// for tuning (converged, no warnings; `fit` set), and why, in one line.
std::string identification_verdict(const nlohmann::json& identification, bool& fit);

/// The page for folder `dir` (files in o.staging, the run's own, are read
/// first). Throws ConfigError at `option` if `dir` is not a
/// folder or holds none of the files a report shows.
ReportResult build_report(const std::filesystem::path& dir, const std::string& option, const ReportOptions& o = {});

/// build_report, then writes DIR/report.html atomically (into o.staging if
/// set). Returns the result.
ReportResult write_report(const std::filesystem::path& dir, const std::string& option, const ReportOptions& o = {});

}  // namespace ddtune
