// The one error type of bad input: ConfigError names where (a JSON pointer, a
// file or an option) and what. Its own header, below config.h, so that the
// JSON reader and the text helpers can throw it without including the
// configuration they are part of.
#pragma once

#include <stdexcept>
#include <string>

#include "experiments/config/safe_text.h"

namespace ddtune {

/// A bad input: `where` is a JSON pointer (or a file or option name).
class ConfigError : public std::runtime_error {
 public:
  /// Both parts are kept printable (safe_text.h): a key, a value or a file
  /// name holding ESC or a newline never reaches the one-line message raw.
  ConfigError(std::string where, std::string what)
      : std::runtime_error(printable(where) + ": " + printable(what)),
        where_(printable(where)),
        what_(printable(what)) {}
  const std::string& where() const { return where_; }
  const std::string& message() const { return what_; }

 private:
  std::string where_, what_;
};

}  // namespace ddtune
