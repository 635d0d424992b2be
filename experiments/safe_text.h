// Text that leaves the program inside another language, and names that become
// file names.
//
// - Every string interpolated into a gnuplot script goes through gp_string():
//   a single-quoted gnuplot string ('' for a quote), in which gnuplot expands
//   neither backquotes nor @macros. Control characters (a newline would end the
//   command) are refused with std::invalid_argument: names reaching a script are
//   checked earlier (check_name), so this is a program error, not a bad input.
// - The one shell command (running gnuplot) quotes its folder with shell_quote().
// - A name the user chooses that becomes part of a file name (a tuning
//   scenario's `name`) must match [A-Za-z0-9_.-]{1,64} and not start with '.'
//   (docs/TUNING.md); check_name() refuses anything else as a ConfigError.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace ddtune {

/// Longest accepted name (check_name).
inline constexpr std::size_t kMaxNameLength = 64;

/// `text` as a gnuplot single-quoted string literal, quotes included.
/// Throws std::invalid_argument if `text` holds a control character.
std::string gp_string(std::string_view text);

/// `text` as one POSIX shell word (single quotes, ' written '\'').
std::string shell_quote(std::string_view text);

/// True if `name` matches [A-Za-z0-9_.-]{1,64} and does not start with '.'.
bool is_safe_name(std::string_view name);

/// Throws ConfigError(where, ...) unless is_safe_name(name).
void check_name(const std::string& name, const std::string& where);

}  // namespace ddtune
