// A command's output files as one set, published all or nothing (review issue
// 8, item D; docs/CONFIG.md, "Output folders").
//
//   OutputSet out(dir, "--out");      // checks dir, locks it, makes a private staging folder
//   out.write("tuning.json", text);    // into the staging folder
//   out.commit();                      // publishes the set; without it, nothing is published
//
// Code that writes files of the set by path writes them below staging() (the
// command passes that folder, not `dir`, to the studies it runs); nothing is
// redirected behind its back: there is no process-wide registry of open sets.
//
// The folder is locked (flock on the folder itself) from the constructor to the
// destructor: a second ddtune run writing into it fails at once. The staging
// folder is `dir/.ddtune-staging-XXXXXX` (mkdtemp, mode 0700). commit() writes
// the manifest `.ddtune-manifest.json` (every file's path, size and FNV-1a 64
// hash) into it, renames it to `dir/.ddtune-publish` (the commit point), removes
// the old manifest, renames each file into `dir`, then the manifest last. A
// reader that finds a manifest whose files all match knows the set is complete
// and from one run. A run killed after the commit point is finished by the next
// OutputSet opened on the folder (roll forward); stale staging folders of
// killed runs are removed then.
#pragma once

#include <filesystem>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "experiments/io/interrupt.h"

namespace ddtune {

class Journal;  // tuner/eval/journal.h

class OutputSet {
 public:
  /// make_output_dir(dir, option), then lock, roll forward, stage. Throws
  /// ConfigError at `option` for a bad folder or when one of `names` (the
  /// files the command will write, relative; a folder ends in '/') is taken by
  /// something publishing cannot replace (publish_collision), and
  /// std::runtime_error if another run holds the lock.
  OutputSet(std::filesystem::path dir, std::string option, const std::vector<std::string>& names = {});
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  /// Writes `content` as `dir/rel` of the set (a relative path, no "..").
  void write(const std::string& rel, const std::string& content);
  /// Publishes every file staged so far (see the file comment). Once.
  void commit();
  /// commit() refuses to publish if `journal` (the run's, not owned; it must
  /// outlive the set's commit) replayed a record that proved forged.
  void watch(const Journal* journal) { journal_ = journal; }

  const std::filesystem::path& dir() const { return dir_; }
  const std::filesystem::path& staging() const { return staging_; }

  static constexpr const char* kManifest = ".ddtune-manifest.json";
  static constexpr const char* kPublish = ".ddtune-publish";
  static constexpr const char* kStagingPrefix = ".ddtune-staging-";

 private:
  std::filesystem::path dir_, staging_;
  ExitCleanup staging_cleanup_;  ///< a forced exit removes the staging folder
  std::string option_;
  int lock_fd_ = -1;
  bool committed_ = false;
  const Journal* journal_ = nullptr;
};

/// Writes `content` to `path` atomically: a temporary name in the same folder
/// (mkostemp, O_EXCL), renamed when complete, so a reader never sees half a
/// file.
void write_file_atomic(const std::filesystem::path& path, const std::string& content);

/// Writes several files all or nothing: every temporary first, then the
/// renames; on any failure no temporary and no new file is left.
void write_files_atomic(const std::vector<std::pair<std::filesystem::path, std::string>>& files);

/// Creates `dir` (and parents) and checks that a file can be created in it (a
/// probe file is created with O_EXCL and removed); a failure, a dangling link or
/// a file at `dir` is a ConfigError at `option`. Every command calls it before
/// computing.
void make_output_dir(const std::filesystem::path& dir, const std::string& option);

/// True if `rel` can name a file of an output set: relative, and no component
/// empty, ".", ".." or starting with ".ddtune-" (the set's own reserved names).
bool safe_set_path(const std::filesystem::path& rel);

/// Why `rel` (a file, or a folder when `folder`) cannot be published into `dir`:
/// a folder where a file goes, or a file where a folder goes; empty when it
/// can (a missing name or a symbolic link, which publishing replaces).
std::string publish_collision(const std::filesystem::path& dir, const std::filesystem::path& rel, bool folder);

/// FNV-1a 64 of `s`, as 16 hex digits (the manifest's hash; not cryptographic).
std::string fnv1a64_hex(const std::string& s);

/// Finishes a publish that a killed run left in `dir` (dir/.ddtune-publish) and
/// removes stale staging folders and atomic-write temporaries (`.NAME.tmp-XXXXXX`,
/// is_stale_temporary). Call only while holding the folder's lock.
void recover_output_dir(const std::filesystem::path& dir);
/// Whether `name` is one of write_file_atomic's temporaries.
bool is_stale_temporary(const std::string& name);

}  // namespace ddtune
