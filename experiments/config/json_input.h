// JSON input: the one function that reads an input file (configuration files,
// `base` files, `bench --config`, `sensitivity --gains`) and the one strict
// parser that all JSON text goes through (files and bundled profiles).
//
// Limits (docs/CONFIG.md, "Limits on input"), each a ConfigError at the file:
// - An input file must be a regular file ("is a directory", "not a regular
//   file" for a FIFO, device or socket; checked with stat before it is opened,
//   and opened non-blocking, so nothing blocks) of at most kMaxInputBytes
//   (16 MiB); no more than that is ever read.
// - Arrays and objects nest at most kMaxJsonDepth (64) levels; deeper input is
//   refused while parsing, before it is built.
// - A key written twice in one object is an error at its JSON pointer (checked
//   with the object's own map, so n keys cost n log n).
// - A number literal too large for a double (1e999) is "number out of range at
//   line L, column C"; other syntax errors keep nlohmann's line and column.
// - Nothing but whitespace may follow the document. A NUL byte anywhere (which
//   nlohmann's lexer would take for the end of the input) is "a NUL byte at
//   line L, column C", after a whole document "trailing content after the JSON
//   document: a NUL byte at ...".
// - Text from the input quoted in a message (keys in pointers, the file name)
//   is made printable (experiments/config/safe_text.h): control characters are escaped.
#pragma once

#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace ddtune {

inline constexpr std::size_t kMaxInputBytes = std::size_t{16} << 20;
inline constexpr std::size_t kMaxJsonDepth = 64;

/// Reads and parses a JSON input file, within the limits above. Throws ConfigError at the file.
nlohmann::json read_json_file(const std::filesystem::path& path);

/// Parses JSON text strictly (limits above); an error is a ConfigError at `source`
/// (a duplicate key: at its JSON pointer).
nlohmann::json parse_json_text(const std::string& text, const std::string& source);

/// A key as a JSON pointer token for messages (RFC 6901: ~ is ~0, / is ~1),
/// made printable (a newline is \n, an ESC \u001b; experiments/config/safe_text.h).
std::string escape_pointer_token(const std::string& key);

}  // namespace ddtune
