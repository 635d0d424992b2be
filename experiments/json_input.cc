#include "experiments/json_input.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

#include "experiments/config.h"

namespace ddtune {

using nlohmann::json;

std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

namespace {

std::string mib(std::size_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

// The kind and size checks, for stat before opening and fstat after.
void check_input_file(const struct stat& st, const std::string& where) {
  if (S_ISDIR(st.st_mode)) throw ConfigError(where, "is a directory");
  if (!S_ISREG(st.st_mode)) throw ConfigError(where, "not a regular file");
  if (static_cast<unsigned long long>(st.st_size) > kMaxInputBytes)
    throw ConfigError(where, "larger than " + mib(kMaxInputBytes) + ", the limit of input files");
}

std::string read_input_file(const std::filesystem::path& path) {
  const std::string where = path.string();
  auto fail = [&where](const char* what) { return ConfigError(where, std::string(what) + ": " + std::strerror(errno)); };
  struct stat st {};
  if (::stat(where.c_str(), &st) != 0) throw fail("cannot open file");
  check_input_file(st, where);
  const int fd = ::open(where.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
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
  StrictBuilder(json& root, const std::string& text, const std::string& source)
      : root_(root), text_(text), source_(source) {}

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
    if (ex.id == 406) throw ConfigError(source_, "number out of range at " + line_column(position));
    std::string msg = ex.what();
    const auto pos = msg.find("parse error");
    if (pos != std::string::npos) msg = msg.substr(pos);
    throw ConfigError(source_, "malformed JSON: " + msg);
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

  std::string line_column(std::size_t position) const {
    const std::size_t end = std::min(position, text_.size());
    const auto lines = std::count(text_.begin(), text_.begin() + static_cast<std::ptrdiff_t>(end), '\n');
    const std::size_t line_start = text_.rfind('\n', end == 0 ? 0 : end - 1);
    const std::size_t column = line_start == std::string::npos || line_start >= end ? end : end - line_start - 1;
    return "line " + std::to_string(lines + 1) + ", column " + std::to_string(column);
  }

  json& root_;
  const std::string& text_;
  const std::string& source_;
  std::vector<Open> stack_;
  json* slot_ = nullptr;
};

}  // namespace

json parse_json_text(const std::string& text, const std::string& source) {
  json root;
  StrictBuilder builder(root, text, source);
  json::sax_parse(text, &builder);
  return root;
}

json read_json_file(const std::filesystem::path& path) { return parse_json_text(read_input_file(path), path.string()); }

}  // namespace ddtune
