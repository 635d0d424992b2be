#include "experiments/safe_text.h"

#include <stdexcept>

#include "experiments/config.h"

namespace ddtune {

std::string gp_string(std::string_view text) {
  std::string out = "'";
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f)
      throw std::invalid_argument("a control character in text for a gnuplot script: " + std::string(text.substr(0, 80)));
    if (c == '\'') out += '\'';
    out += c;
  }
  return out + "'";
}

std::string shell_quote(std::string_view text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

bool is_safe_name(std::string_view name) {
  if (name.empty() || name.size() > kMaxNameLength || name.front() == '.') return false;
  for (char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '.' || c == '-';
    if (!ok) return false;
  }
  return true;
}

void check_name(const std::string& name, const std::string& where) {
  if (!is_safe_name(name))
    throw ConfigError(where, "must be 1 to " + std::to_string(kMaxNameLength) +
                                 " characters from A-Z a-z 0-9 _ . - and not start with '.' (it becomes part of file names)");
}

}  // namespace ddtune
