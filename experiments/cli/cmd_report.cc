// `ddtune report DIR`: DIR/report.html, one self-contained page of what the
// study folder holds (experiments/report/html_report.h, docs/REPORT.md).
#include <cstdio>

#include "experiments/cli/commands.h"
#include "experiments/io/output_set.h"
#include "experiments/report/html_report.h"

namespace ddtune {

void register_report(CLI::App& app, Commands& cmds) {
  struct Opts : CommonOptions {
    std::string dir;
  };
  auto o = std::make_shared<Opts>();
  const CommandSpec spec{
      .config = nullptr, .out = false, .no_plots = "tables only, no gnuplot figures", .report = false, .quiet = false};
  auto* sub = register_command(
      app, cmds, "report",
      "Write DIR/report.html: one self-contained page (inline SVG figures, no scripts, nothing fetched) of what a "
      "folder holds, and of the folders in it: the verdict first, then tuned gains, responses, requirements, rate "
      "checks, the comparison, staircase, exported controller, simulated run, identification, sensitivity, Pareto "
      "front, robot and problem, convergence, provenance (docs/REPORT.md)",
      spec, o, [](const Opts& o) {
        ReportOptions ro;
        ro.figures = !o.no_plots;
        const ReportResult r = write_report(o.dir, o.dir, ro);
        std::fprintf(stderr, "report: wrote %s/report.html (%zu sections, %d figures%s)\n", o.dir.c_str(),
                     r.sections.size(), r.figures,
                     r.figures_missing ? (", " + std::to_string(r.figures_missing) + " missing").c_str() : "");
        std::fprintf(stderr, "report: verdict: %s\n", r.verdict.c_str());
        return 0;
      });
  sub->add_option("dir", o->dir, "folder written by tune, compare, staircase, sensitivity, pareto, simulate, rate-check, export, identify or reproduce, or one holding such folders")->required();
}

void write_run_report(const OutputSet& out, const char* command, bool figures) {
  // The run's outputs matter more than their page: a report that fails (a
  // broken file of an earlier run in the folder, say) is a warning.
  try {
    ReportOptions ro;
    ro.figures = figures;
    ro.staging = out.staging();
    const ReportResult r = write_report(out.dir(), "--report", ro);
    std::fprintf(stderr, "%s: wrote %s/report.html (%zu sections, %d figures)\n", command, out.dir().c_str(),
                 r.sections.size(),
                 r.figures);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: warning: report.html not written: %s\n", command, e.what());
  }
}

void add_report_flag(CLI::App* sub, bool& report) {
  sub->add_flag("--report", report,
                "also write report.html into --out (as `ddtune report` would), published with the other outputs");
}

}  // namespace ddtune
