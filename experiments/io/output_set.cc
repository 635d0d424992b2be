#include "experiments/io/output_set.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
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

#include "experiments/config/config_error.h"
#include "experiments/config/safe_text.h"
#include "experiments/io/interrupt.h"
#include "tuner/eval/journal.h"

namespace ddtune {

namespace fs = std::filesystem;

namespace {

fs::path normal_absolute(const fs::path& p) {
  fs::path n = fs::absolute(p).lexically_normal();
  if (!n.has_filename() && n.has_parent_path() && n != n.root_path()) n = n.parent_path();  // "out/" -> "out"
  return n;
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

bool safe_set_path(const fs::path& rel) {
  if (rel.empty() || rel.is_absolute() || rel.has_root_name() || rel.has_root_directory()) return false;
  for (const fs::path& part : rel) {
    const std::string s = part.string();
    if (s.empty() || s == "." || s == ".." || s.rfind(".ddtune-", 0) == 0) return false;
  }
  return true;
}

std::string publish_collision(const fs::path& dir, const fs::path& rel, bool folder) {
  std::error_code ec;
  fs::path at = dir;
  for (const fs::path& part : rel.parent_path()) {
    at /= part;
    const fs::file_status st = fs::symlink_status(at, ec);
    if (!fs::exists(st) || fs::is_symlink(st)) return {};  // created, or the link replaced, at publish
    if (!fs::is_directory(st)) return at.string() + " is a file, where this output set needs a folder";
  }
  at = dir / rel;
  const fs::file_status st = fs::symlink_status(at, ec);
  if (!fs::exists(st) || fs::is_symlink(st)) return {};
  if (folder && !fs::is_directory(st)) return at.string() + " is a file, where this output set needs a folder";
  if (!folder && fs::is_directory(st)) return at.string() + " is a folder, where this output set writes a file";
  return {};
}

namespace {

// Creates the folders of `rel`'s parent below `dir`. A symbolic link where the
// set needs a folder is replaced by a folder (the link is removed, never
// followed: a planted link must not take the files elsewhere); a file there is
// an error (check_publishable finds it before the commit point).
void make_parents(const fs::path& dir, const fs::path& rel) {
  fs::path at = dir;
  for (const fs::path& part : rel.parent_path()) {
    at /= part;
    std::error_code ec;
    fs::file_status st = fs::symlink_status(at, ec);
    if (fs::is_symlink(st)) {
      if (!fs::remove(at, ec) || ec) throw std::runtime_error("cannot replace the symbolic link " + at.string());
      st = fs::file_status(fs::file_type::not_found);
    }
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
// An entry whose path is not a safe name below `dir` (safe_set_path) or whose
// file is not a regular file of `from` is skipped with a warning, and so is an
// entry that cannot be moved; then the set is incomplete and no manifest is
// published. `from` is always removed: a folder never stays stuck.
void finish_publish(const fs::path& dir, const fs::path& from) {
  std::error_code ec;
  const fs::path manifest = from / OutputSet::kManifest;
  const bool pending = fs::is_regular_file(fs::symlink_status(manifest, ec));
  const nlohmann::json m = pending ? nlohmann::json::parse(read_all(manifest), nullptr, false) : nlohmann::json();
  if (m.is_object() && m.contains("files") && m["files"].is_array()) {
    fs::remove(dir / OutputSet::kManifest, ec);
    bool complete = true;
    for (const auto& f : m["files"]) {
      const nlohmann::json* path = f.is_object() && f.contains("path") ? &f["path"] : nullptr;
      const std::string name = path && path->is_string() ? path->get<std::string>() : std::string();
      const fs::path rel(name);
      if (!safe_set_path(rel)) {
        std::fprintf(stderr, "ddtune: %s: refused the entry \"%s\" of an interrupted publish: not a name below the "
                             "folder\n", dir.string().c_str(), printable(name).c_str());
        complete = false;
        continue;
      }
      const fs::file_status st = fs::symlink_status(from / rel, ec);
      if (!fs::exists(st)) continue;  // moved before a kill
      try {
        if (!fs::is_regular_file(st)) throw std::runtime_error("not a regular file");
        // The source too is below the publish folder itself: no component may be a
        // link (a planted `.ddtune-publish/sub -> elsewhere` would take a file from there).
        fs::path at = from;
        for (const fs::path& part : rel.parent_path()) {
          at /= part;
          if (!fs::is_directory(fs::symlink_status(at, ec)))
            throw std::runtime_error("a component of its path in the publish folder is not a folder");
        }
        make_parents(dir, rel);
        fs::rename(from / rel, dir / rel);  // replaces a file or a planted link, never follows it
      } catch (const std::exception& e) {
        std::fprintf(stderr, "ddtune: %s: could not finish publishing %s: %s; skipped\n", dir.string().c_str(),
                     printable(rel.string()).c_str(), e.what());
        complete = false;
      }
    }
    if (complete) fs::rename(manifest, dir / OutputSet::kManifest, ec);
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

// write_temp's names, `.NAME.tmp-XXXXXX`: a run killed between writing and
// renaming (the journal, the manifest written into the folder itself) leaves one.
bool is_stale_temporary(const std::string& name) {
  const std::size_t t = name.rfind(".tmp-");
  return name.size() > 1 && name[0] == '.' && t != std::string::npos && t > 0 && t + 11 == name.size();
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
    else if (is_stale_temporary(name)) fs::remove(e.path(), ec);  // a link itself, never its target
  }
}

namespace {

// Writes `content` to a new temporary file beside `path` and returns its name:
// `.NAME.tmp-XXXXXX` with a random suffix, created by mkstemp (O_CREAT | O_EXCL,
// so an existing file or a planted symbolic link is never opened or followed).
fs::path write_temp(const fs::path& path, const std::string& content) {
  std::string name = ".";  // appended, not "." + s + "...": GCC 12 -O3 flags that with a false -Wrestrict
  name += path.filename().string();
  name += ".tmp-XXXXXX";
  std::string tmpl = (path.parent_path() / name).string();
  const int fd = ::mkostemp(tmpl.data(), O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot create a temporary file for " + path.string() + ": " + std::strerror(errno));
  bool ok = ::fchmod(fd, 0644) == 0;
  for (std::size_t done = 0; ok && done < content.size();) {
    const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
    if (w < 0 && errno == EINTR) continue;
    ok = w > 0;
    if (ok) done += static_cast<std::size_t>(w);
  }
  ok = ::close(fd) == 0 && ok;
  if (!ok) {
    ::unlink(tmpl.c_str());
    throw std::runtime_error("cannot write " + path.string());
  }
  return tmpl;
}

}  // namespace

void write_files_atomic(const std::vector<std::pair<fs::path, std::string>>& given) {
  const std::vector<std::pair<fs::path, std::string>>& files = given;
  std::vector<fs::path> temps;
  std::vector<ExitCleanup> cleanup(files.size());  // a forced exit removes the temporaries
  std::error_code ec;
  try {
    for (const auto& [path, content] : files) {
      temps.push_back(write_temp(path, content));
      cleanup[temps.size() - 1].reset(temps.back().string());
    }
  } catch (...) {
    for (const auto& t : temps) fs::remove(t, ec);
    throw;
  }
  // All written: now rename. If one rename fails, undo the ones done and drop
  // the remaining temporaries, so a reader finds either every file or none new.
  for (std::size_t i = 0; i < files.size(); ++i) {
    fs::rename(temps[i], files[i].first, ec);
    if (ec) {
      const std::string what = "cannot rename " + temps[i].string() + " to " + files[i].first.string() + ": " +
                               ec.message();
      std::error_code ignore;
      for (std::size_t j = 0; j < i; ++j) fs::remove(files[j].first, ignore);
      for (std::size_t j = i; j < files.size(); ++j) fs::remove(temps[j], ignore);
      throw std::runtime_error(what);
    }
  }
}

void write_file_atomic(const fs::path& path, const std::string& content) {
  write_files_atomic({{path, content}});
}

void make_output_dir(const fs::path& dir, const std::string& option) {
  std::error_code ec;
  const fs::file_status link = fs::symlink_status(dir, ec);
  if (fs::is_symlink(link) && !fs::exists(fs::status(dir, ec)))
    throw ConfigError(option, dir.string() + " is a symbolic link to " + fs::read_symlink(dir, ec).string() +
                                  ", which does not exist (remove the link or create its target folder)");
  if (fs::exists(link) && !fs::is_directory(fs::status(dir, ec)))
    throw ConfigError(option, dir.string() + " exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    // create_directories reports a dangling link or a file among the parents as "File exists".
    std::string why = ec ? ec.message() : "not a folder";
    if (ec == std::errc::file_exists) why = "a part of the path exists and is not a folder (or is a dangling link)";
    throw ConfigError(option, "cannot create output folder " + dir.string() + ": " + why);
  }
  // Probe: a file must be creatable here, found now rather than after the computing.
  std::string probe = (dir / ".ddtune-probe-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());  // O_CREAT | O_EXCL, mode 0600
  if (fd < 0)
    throw ConfigError(option, "cannot write into output folder " + dir.string() + ": " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

OutputSet::OutputSet(fs::path dir, std::string option, const std::vector<std::string>& names)
    : option_(std::move(option)) {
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
    {
      std::lock_guard<std::mutex> publishing(publish_mutex());  // a forced exit waits for a roll-forward
      recover_output_dir(dir_);
    }
    // The names the command will write, checked now rather than after the
    // computing; commit() checks every staged name again before the commit point.
    std::vector<std::string> all = names;
    all.push_back(kManifest);  // the set's own manifest name, too
    for (const std::string& n : all) {
      const bool folder = !n.empty() && n.back() == '/';
      const fs::path rel = folder ? n.substr(0, n.size() - 1) : n;
      if (const std::string why = publish_collision(dir_, rel, folder); !why.empty())
        throw ConfigError(option_, why + " (remove or rename it)");
    }
    std::string tmpl = (dir_ / (std::string(kStagingPrefix) + "XXXXXX")).string();
    if (!::mkdtemp(tmpl.data()))
      throw std::runtime_error(option_ + ": cannot create a staging folder in " + dir.string() + ": " +
                               std::strerror(errno));
    staging_ = tmpl;
    staging_cleanup_.reset(staging_.string());
  } catch (...) {
    ::close(lock_fd_);
    throw;
  }
}

OutputSet::~OutputSet() {
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
  ::close(lock_fd_);  // releases the lock
}

void OutputSet::write(const std::string& rel, const std::string& content) {
  const fs::path r(rel);
  if (!safe_set_path(r))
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
  // Before the commit point: a name that cannot be published fails the run
  // here, with the folder's previous set unchanged and the folder usable.
  if (const Journal* j = journal_; j && j->tampered())
    throw ConfigError("--resume", "a record of the journal " + j->file().string() +
                                      " disagrees with its re-evaluation (edited, or written by another build): "
                                      "nothing was published; run without --resume to start afresh");
  if (const std::string why = publish_collision(dir_, kManifest, false); !why.empty())
    throw ConfigError(option_, why + "; nothing was published (remove or rename it and run again)");
  for (const fs::path& rel : rels) {
    if (!safe_set_path(rel)) throw std::logic_error("OutputSet::commit: a staged name is not safe: " + rel.string());
    if (const std::string why = publish_collision(dir_, rel, false); !why.empty())
      throw ConfigError(option_, why + "; nothing was published (remove or rename it and run again)");
  }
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
  std::lock_guard<std::mutex> publishing(publish_mutex());  // a forced exit waits: all published, or none
  fs::rename(staging_, publish);  // the commit point: from here a killed run is rolled forward
  committed_ = true;
  staging_cleanup_.release();
  finish_publish(dir_, publish);
}

}  // namespace ddtune
