// `ddtune identify` (docs/IDENTIFY.md): the log file read and checked, the
// fit of tuner/identify run, its outputs written.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "tuner/analysis/sensitivity.h"
#include "tuner/identify/identify.h"

namespace ddtune {

/// Reads a log CSV (docs/IDENTIFY.md, "The log"): a header naming `t`,
/// `V_r`, `V_l` and at least one measured signal (x, y, phi, v, omega, i_r,
/// i_l, w_r, w_l); trajectory.csv's other columns are accepted and ignored.
/// Throws ConfigError naming the file and the line or column for anything
/// else: an unknown or repeated column, a missing one, a field that is not a
/// finite number, times that do not increase, a voltage beyond v_max, fewer
/// rows than `free_count` + 2, or a log longer than the run limits.
RobotLog parse_log(const std::string& text, const std::string& name, double v_max, std::size_t free_count);
/// parse_log of a file.
RobotLog read_log(const std::filesystem::path& path, double v_max, std::size_t free_count);

/// The free parameters named in `list` ("I_body,cg_offset"), or ConfigError at `where`.
std::vector<int> parse_free_list(const std::string& list, const std::string& where);

/// identification.json.
nlohmann::ordered_json identification_json(const IdentifyResult& r, const IdentifyOptions& o, const RobotLog& log,
                                           const std::string& log_name, const Config& guess);
/// identified_robot.json: the guess's robot and motor with the estimates.
nlohmann::ordered_json identified_robot_json(const IdentifyResult& r, const Config& guess, const std::string& log_name);
/// identification.csv: t, and each logged signal measured and simulated.
std::string identification_csv(const IdentifyResult& r, const RobotLog& log);
/// The gnuplot scripts of identification.png (measured against simulated)
/// and identification_residuals.png, from identification.csv.
std::string identification_figure_script(const RobotLog& log, double holdout_from, bool residuals);

/// The signals named in `list` ("x,y,v"), or ConfigError at `where`.
std::vector<int> parse_signal_list(const std::string& list, const std::string& where);
/// excitation.csv: t, V_r, V_l.
std::string excitation_csv(const RobotLog& log);
/// excitation_expected.csv: t, V_r, V_l and the signals the robot model gives (noise-free).
std::string identification_csv_of_log(const RobotLog& log);
/// The gnuplot script of excitation.png (voltages, path, speeds), from excitation_expected.csv.
std::string excitation_figure_script(const RobotLog& log, double v_max);
/// design.json.
nlohmann::ordered_json design_json(const DesignResult& r, const DesignOptions& o, const std::string& robot_name,
                                   const Config& robot);

/// The robot uncertainty for `tune --robust` from an identification.json
/// (docs/IDENTIFY.md, "Into tuning"): `base` (the config's
/// sensitivity.uncertain, or its default) with each parameter the file
/// estimated replaced: a normal spread of its relative standard error, or
/// kUnidentifiedSpread where the log could not pin it down; K_t's spread also
/// goes to K_b (one motor constant). Parameters the robust cost cannot vary
/// (I_wheel_diam, viscous_friction: not robot-sample parameters) are left out
/// and said in `notes`. ConfigError at the file and field for anything else.
std::vector<UncertainParameter> uncertainty_from_identification(const std::filesystem::path& file,
                                                                 const std::vector<UncertainParameter>& base,
                                                                 std::vector<std::string>& notes);
/// The spread given to a parameter the log could not pin down.
inline constexpr double kUnidentifiedSpread = 0.3;

}  // namespace ddtune
