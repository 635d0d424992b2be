// Figures, drawn by gnuplot (Debian's gnuplot-nox) from the CSV files the
// commands write. Each figure's gnuplot script is kept next to its PNG so a
// reader can re-render or restyle it; `gnuplot results/NAME.gp` redraws it.
#pragma once

#include <filesystem>
#include <string>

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

}  // namespace ddtune
