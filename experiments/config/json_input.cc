#include "experiments/config/json_input.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

#include "experiments/config/config_error.h"
#include "experiments/config/safe_text.h"

namespace ddtune {

using nlohmann::json;

std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return printable(out);  // a token is shown in messages: no control character leaves raw
}

namespace {

std::string mib(std::size_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

// "line L, column C" of byte `position` of `text` (lines from 1, columns from 0 as nlohmann counts them).
std::string line_column(const std::string& text, std::size_t position) {
  const std::size_t end = std::min(position, text.size());
  const auto lines = std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(end), '\n');
  const std::size_t line_start = text.rfind('\n', end == 0 ? 0 : end - 1);
  const std::size_t column = line_start == std::string::npos || line_start >= end ? end : end - line_start - 1;
  return "line " + std::to_string(lines + 1) + ", column " + std::to_string(column);
}

// The kind and size checks, for stat before opening and fstat after.
void check_input_file(const struct stat& st, const std::string& where) {
  if (S_ISDIR(st.st_mode)) throw ConfigError(where, "is a directory");
  if (!S_ISREG(st.st_mode)) throw ConfigError(where, "not a regular file");
  if (static_cast<unsigned long long>(st.st_size) > kMaxInputBytes)
    throw ConfigError(where, "larger than " + mib(kMaxInputBytes) + ", the limit of input files");
}

std::string read_input_file(const std::filesystem::path& path) {
  const std::string where = printable(path.string());  // the name as messages show it
  const std::string name = path.string();                // the name opened
  auto fail = [&where](const char* what) { return ConfigError(where, std::string(what) + ": " + std::strerror(errno)); };
  struct stat st {};
  if (::stat(name.c_str(), &st) != 0) throw fail("cannot open file");
  check_input_file(st, where);
  const int fd = ::open(name.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw fail("cannot open file");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::fstat(fd, &st) != 0) throw fail("cannot read file");
  check_input_file(st, where);  // the file opened may not be the one checked
  std::string text;
  std::vector<char> buf(std::size_t{1} << 16);
  while (text.size() <= kMaxInputBytes) {
    const ssize_t n = ::read(fd, buf.data(), std::min(buf.size(), kMaxInputBytes + 1 - text.size()));
    if (n == 0) return text;
    if (n < 0) {
      if (errno == EINTR) continue;
      throw fail("cannot read file");
    }
    text.append(buf.data(), static_cast<std::size_t>(n));
  }
  throw ConfigError(where, "larger than " + mib(kMaxInputBytes) + ", the limit of input files");
}

// Builds the document from nlohmann's SAX events, checking as it goes: nesting
// depth, keys written twice (at their pointer), and a clean message for parse
// errors. Containers under construction are kept on a stack with the key (in
// an object) under which the next value goes.
class StrictBuilder {
 public:
  /// `end`: where the parsed text ends, before the whole `text` if a NUL byte stands there.
  StrictBuilder(json& root, const std::string& text, const std::string& source, std::size_t end)
      : root_(root), text_(text), source_(source), end_(end) {}

  bool null() { return put(nullptr); }
  bool boolean(bool v) { return put(v); }
  bool number_integer(json::number_integer_t v) { return put(v); }
  bool number_unsigned(json::number_unsigned_t v) { return put(v); }
  bool number_float(json::number_float_t v, const json::string_t&) { return put(v); }
  bool string(json::string_t& v) { return put(std::move(v)); }
  bool binary(json::binary_t& v) { return put(json::binary(std::move(v))); }
  bool start_object(std::size_t) { return open(json::object()); }
  bool start_array(std::size_t) { return open(json::array()); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }

  bool key(json::string_t& k) {
    json& object = *stack_.back().value;
    if (object.contains(k)) throw ConfigError(pointer() + "/" + escape_pointer_token(k), "key written twice in one object");
    slot_ = &object[k];
    stack_.back().key = std::move(k);
    return true;
  }

  bool parse_error(std::size_t position, const std::string&, const json::exception& ex) {
    if (end_ < text_.size() && position > end_) throw nul_error(false);  // cut short by the NUL (read past it)
    if (ex.id == 406) throw ConfigError(source_, "number out of range at " + line_column(text_, position));
    std::string msg = ex.what();
    const auto pos = msg.find("parse error");
    if (pos != std::string::npos) msg = msg.substr(pos);
    throw ConfigError(source_, "malformed JSON: " + printable(msg));
  }

  /// The error of the NUL byte at the end of the parsed text; `after_document`: a whole document came before it.
  ConfigError nul_error(bool after_document) const {
    return ConfigError(source_, std::string(after_document ? "trailing content after the JSON document: " : "") +
                                    "a NUL byte at " + line_column(text_, end_) + " (JSON text holds none)");
  }

 private:
  struct Open {
    json* value;
    std::string key;  // objects: the key of the value being read
  };

  // Stores a value where the parser stands; returns where it went.
  json* place(json&& v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    json& top = *stack_.back().value;
    if (top.is_array()) {
      top.push_back(std::move(v));
      return &top.back();
    }
    *slot_ = std::move(v);
    return slot_;
  }
  bool put(json&& v) {
    place(std::move(v));
    return true;
  }
  bool open(json&& v) {
    if (stack_.size() >= kMaxJsonDepth)
      throw ConfigError(source_, "arrays and objects nest deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    json* where = place(std::move(v));
    stack_.push_back({where, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }

  // JSON pointer of the innermost open container.
  std::string pointer() const {
    std::string p;
    for (std::size_t i = 0; i + 1 < stack_.size(); ++i)
      p += "/" + (stack_[i].value->is_array() ? std::to_string(stack_[i].value->size() - 1)
                                              : escape_pointer_token(stack_[i].key));
    return p;
  }

  json& root_;
  const std::string& text_;
  const std::string& source_;
  std::size_t end_;
  std::vector<Open> stack_;
  json* slot_ = nullptr;
};

}  // namespace

json parse_json_text(const std::string& text, const std::string& source_name) {
  const std::string source = printable(source_name);
  // nlohmann's lexer takes a NUL byte for the end of the input, so that
  // `{} NUL garbage` would parse as `{}`. JSON text holds no raw NUL (inside a
  // string it is written \u0000): the text up to the first NUL is parsed, and
  // the NUL is then an error at its place; so is an error there that only the
  // NUL caused (the document cut short by it). Anything else after the
  // document, other than whitespace, is a syntax error (strict parsing).
  const std::size_t nul = std::min(text.find('\0'), text.size());
  json root;
  StrictBuilder builder(root, text, source, nul);
  json::sax_parse(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(nul), &builder, json::input_format_t::json,
                  true);
  if (nul < text.size()) throw builder.nul_error(true);
  return root;
}

json read_json_file(const std::filesystem::path& path) { return parse_json_text(read_input_file(path), path.string()); }

}  // namespace ddtune
