#include "experiments/output_set.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "experiments/output.h"
#include "experiments/simulate.h"

namespace ddtune {

namespace fs = std::filesystem;

namespace {

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}
std::vector<OutputSet*>& registry() {
  static std::vector<OutputSet*> r;
  return r;
}

fs::path normal_absolute(const fs::path& p) {
  fs::path n = fs::absolute(p).lexically_normal();
  if (!n.has_filename() && n.has_parent_path() && n != n.root_path()) n = n.parent_path();  // "out/" -> "out"
  return n;
}

// `p` relative to `dir` if it is below it (lexically), else empty.
fs::path below(const fs::path& p, const fs::path& dir) {
  const fs::path rel = normal_absolute(p).lexically_relative(dir);
  if (rel.empty() || *rel.begin() == "..") return {};
  return rel;
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Creates the folders of `rel`'s parent below `dir`, refusing a symbolic link
// among them (a planted link must not take the files elsewhere).
void make_parents(const fs::path& dir, const fs::path& rel) {
  fs::path at = dir;
  for (const fs::path& part : rel.parent_path()) {
    at /= part;
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(at, ec);
    if (fs::is_symlink(st)) throw std::runtime_error("cannot publish into " + at.string() + ": a symbolic link");
    if (!fs::exists(st)) {
      fs::create_directory(at, ec);
      if (ec) throw std::runtime_error("cannot create " + at.string() + ": " + ec.message());
    } else if (!fs::is_directory(st)) {
      throw std::runtime_error("cannot publish into " + at.string() + ": not a folder");
    }
  }
}

// Moves the files listed in `from`'s manifest into `dir`, then the manifest.
// A kill after the manifest has been moved (and before `from` is removed)
// leaves `from` without one: then the set in `dir` is already complete, and
// only `from` is removed; the manifest in `dir` is replaced only by a new one.
void finish_publish(const fs::path& dir, const fs::path& from) {
  std::error_code ec;
  const fs::path manifest = from / OutputSet::kManifest;
  const bool pending = fs::is_regular_file(fs::symlink_status(manifest, ec));
  const nlohmann::json m = pending ? nlohmann::json::parse(read_all(manifest), nullptr, false) : nlohmann::json();
  if (m.is_object() && m.contains("files") && m["files"].is_array()) {
    fs::remove(dir / OutputSet::kManifest, ec);
    for (const auto& f : m["files"]) {
      const fs::path rel = f.value("path", "");
      if (rel.empty() || rel.is_absolute() || *rel.begin() == "..") continue;
      if (!fs::exists(fs::symlink_status(from / rel, ec))) continue;  // moved before a kill
      make_parents(dir, rel);
      fs::rename(from / rel, dir / rel);  // replaces a file or a planted link, never follows it
    }
    fs::rename(manifest, dir / OutputSet::kManifest);
  }
  fs::remove_all(from, ec);
}

}  // namespace

std::string fnv1a64_hex(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

void recover_output_dir(const fs::path& dir) {
  std::error_code ec;
  const fs::path publish = dir / OutputSet::kPublish;
  const fs::file_status st = fs::symlink_status(publish, ec);
  if (fs::is_directory(st)) finish_publish(dir, publish);
  else if (fs::exists(st)) fs::remove(publish, ec);  // not ours: a planted link or file
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(OutputSet::kStagingPrefix, 0) == 0) fs::remove_all(e.path(), ec);  // never follows links
  }
}

OutputSet::OutputSet(fs::path dir, std::string option) : option_(std::move(option)) {
  make_output_dir(dir, option_);
  dir_ = normal_absolute(dir);
  lock_fd_ = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (lock_fd_ < 0) throw std::runtime_error(option_ + ": cannot open " + dir_.string() + ": " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(lock_fd_);
    if (err == EWOULDBLOCK) throw std::runtime_error(option_ + ": another ddtune run is writing into " + dir.string());
    throw std::runtime_error(option_ + ": cannot lock " + dir.string() + ": " + std::strerror(err));
  }
  try {
    recover_output_dir(dir_);
    std::string tmpl = (dir_ / (std::string(kStagingPrefix) + "XXXXXX")).string();
    if (!::mkdtemp(tmpl.data()))
      throw std::runtime_error(option_ + ": cannot create a staging folder in " + dir.string() + ": " +
                               std::strerror(errno));
    staging_ = tmpl;
  } catch (...) {
    ::close(lock_fd_);
    throw;
  }
  std::lock_guard<std::mutex> g(registry_mutex());
  registry().push_back(this);
}

OutputSet::~OutputSet() {
  {
    std::lock_guard<std::mutex> g(registry_mutex());
    auto& r = registry();
    for (auto it = r.begin(); it != r.end(); ++it)
      if (*it == this) {
        r.erase(it);
        break;
      }
  }
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
  ::close(lock_fd_);  // releases the lock
}

fs::path OutputSet::staged(const fs::path& p) {
  std::lock_guard<std::mutex> g(registry_mutex());
  for (const OutputSet* s : registry()) {
    const fs::path rel = below(p, s->dir_);
    if (rel.empty() && normal_absolute(p) != s->dir_) continue;
    if (!rel.empty() && rel.begin()->string().rfind(kStagingPrefix, 0) == 0) return p;  // already staged
    return rel.empty() || rel == "." ? s->staging_ : s->staging_ / rel;
  }
  return p;
}

void OutputSet::write(const std::string& rel, const std::string& content) {
  const fs::path r(rel);
  if (r.empty() || r.is_absolute() || r.lexically_normal().string().rfind("..", 0) == 0)
    throw std::logic_error("OutputSet::write: not a relative path below the folder: " + rel);
  std::error_code ec;
  fs::create_directories((staging_ / r).parent_path(), ec);
  write_file_atomic(staging_ / r, content);
}

void OutputSet::commit() {
  if (committed_) throw std::logic_error("OutputSet::commit called twice");
  nlohmann::ordered_json files = nlohmann::ordered_json::array();
  std::vector<fs::path> rels;
  for (const auto& e : fs::recursive_directory_iterator(staging_)) {
    if (!e.is_regular_file()) continue;
    rels.push_back(e.path().lexically_relative(staging_));
  }
  std::sort(rels.begin(), rels.end());
  for (const fs::path& rel : rels) {
    const std::string text = read_all(staging_ / rel);
    files.push_back({{"path", rel.generic_string()}, {"size", text.size()}, {"fnv1a64", fnv1a64_hex(text)}});
  }
  const nlohmann::ordered_json manifest = {
      {"description",
       "the files of the last complete ddtune output set in this folder; the set is complete when each listed file "
       "exists with this size and FNV-1a 64 hash"},
      {"files", files}};
  write_file_atomic(staging_ / kManifest, manifest.dump(2) + "\n");
  const fs::path publish = dir_ / kPublish;
  fs::rename(staging_, publish);  // the commit point: from here a killed run is rolled forward
  committed_ = true;
  finish_publish(dir_, publish);
}

}  // namespace ddtune
