// Figures, drawn by gnuplot (Debian's gnuplot-nox) from the CSV files the
// commands write. Each figure's gnuplot script is kept next to its PNG so a
// reader can re-render or restyle it; `gnuplot results/NAME.gp` redraws it.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "experiments/config/safe_text.h"

namespace ddtune {

/// True if a `gnuplot` program can be run.
bool gnuplot_available();

/// Runs gnuplot in folder `dir` on `script`, which must write `NAME.png` there
/// (paths in the script are relative to `dir`); keeps the script as NAME.gp.
/// The PNG is drawn under a temporary name and renamed when complete.
/// Returns false (and leaves no PNG) if gnuplot is missing or fails.
bool render_gnuplot(const std::string& script, const std::filesystem::path& dir, const std::string& name);

/// "NAME: K1 = ..., KI_tau = ..., integrator_init ...": a run figure's title.
std::string run_figure_title(const std::string& name, const Config& cfg);

/// render_gnuplot, and on failure one line on stderr, "LABEL: warning: could not
/// draw NAME.png (...)": a figure a command promises is never silently missing.
bool draw_figure(const std::string& script, const std::filesystem::path& dir, const std::string& name,
                 const std::string& label);

/// The paper-style six-panel figure of one run (like the paper's Figures 8-15):
/// path of robot and target, v, omega, phi, wheel torques and motor voltages
/// against t, from a trajectory.csv. `v_max` is the limiter's voltage (titles).
/// The torque and voltage panels are scaled to t >= 0.5 s (the start's spike
/// runs off the panel, as said in its title); a path much wider than high is
/// drawn without equal axes (said in its title).
std::string paper_figure_script(const std::string& csv, const std::string& name, const std::string& title,
                                double v_max);

/// One run drawn in a response figure: its legend label and its trajectory.csv
/// (a path as gnuplot is to open it, relative to the folder it runs in).
struct ResponseRun {
  std::string label, csv;
  bool reference = false;  ///< the reference run (start gains): drawn thick and grey
};
/// One scenario's row of a response figure.
struct ResponseScenario {
  std::string name;
  bool stationary = false;               ///< the target is a point: drawn as a marker
  std::optional<double> arrival_radius;  ///< the settle limit on e_r [m]; none: not drawn
  std::optional<double> v_max;           ///< the limiter's voltage [V]; none: not drawn
  std::vector<ResponseRun> runs;
};

/// The response figure's size in pixels for `rows` scenarios.
inline constexpr int kResponseFigureWidth = 1500;
int response_figure_height(std::size_t rows, std::size_t runs, bool titled);

/// gnuplot commands (after `set terminal` and `set output`) drawing one row per
/// scenario: the path with the target (a marked point for a stationary one,
/// equal axes), and against t the distance error e_r (log scale from a tenth of
/// the settle limit, the limit dotted), v, omega and the applied voltages (right
/// solid, left dashed, +-V_max dotted). A reference run (`reference`: the start
/// gains) is drawn thick and grey, the others in the palette's colours. One legend for the figure, in a band above the rows; no
/// text is drawn inside a plot area. `title` (may be empty) goes above the
/// legend. A legend-only plot sets the gnuplot variable ddtune_legend to 1 while
/// it is drawn (the report's figures mark the plot areas of the others).
std::string response_figure_commands(const std::vector<ResponseScenario>& rows, const std::string& title);

}  // namespace ddtune
