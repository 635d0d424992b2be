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
// - Text the user wrote that an error message quotes (a key, a JSON pointer
//   built from keys, a string value, a file name) goes through printable(), so
//   that a message stays one line of plain text: a newline or an ESC in a key
//   cannot end the line or drive the terminal.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace ddtune {

/// Longest accepted name (is_safe_name; config.h's check_name).
inline constexpr std::size_t kMaxNameLength = 64;

/// `text` as a gnuplot single-quoted string literal, quotes included.
/// Throws std::invalid_argument if `text` holds a control character.
std::string gp_string(std::string_view text);

/// `text` as one POSIX shell word (single quotes, ' written '\'').
std::string shell_quote(std::string_view text);

/// True if `name` matches [A-Za-z0-9_.-]{1,64} and does not start with '.'.
bool is_safe_name(std::string_view name);

/// `text` with everything that is not printable escaped, for error messages:
/// a newline, carriage return and tab as \n, \r, \t; other C0 controls, DEL
/// and the C1 controls U+0080..U+009F as \u00XX; the bidirectional-text
/// controls U+200E, U+200F, U+202A..U+202E and U+2066..U+2069 as \uXXXX; bytes
/// that are not UTF-8 as \xXX. Printable ASCII (the backslash included) and
/// other valid UTF-8 pass unchanged, so printable(printable(s)) == printable(s):
/// text may pass through it at more than one layer.
std::string printable(std::string_view text);

/// Shortest decimal form that reads back to the same double (std::to_chars);
/// "null" for a number that is not finite.
std::string format_double(double x);

}  // namespace ddtune
