#pragma once
// Outputs are never half-written: files go to a temporary name and are renamed into place;
// a directory of outputs is assembled beside its target and swapped in on Commit().
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace lyap {

// Throws InputError unless `path` can name a file to write: its directory exists and it is
// not a directory itself. For a command to check its outputs before its work.
void RequireWritableFilePath(const std::filesystem::path& path);

// Writes `content` to `path` via `path.tmp-<pid>` and rename(2). Throws InputError if the
// directory is missing or not writable.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& content);

// For a finished result whose output directory could not be written (a full disk, a lost
// mount): writes `files` (name, contents) into a new directory lyap-rescued-PID-K under the
// first of $TMPDIR, /tmp, /dev/shm and $HOME that takes all of them (a full disk often spares
// a tmpfs), and returns it; an empty path when none does. Never throws.
std::filesystem::path WriteRescueCopy(
    const std::vector<std::pair<std::string, std::string>>& files);

// A directory of outputs: written into a staging directory beside the target and swapped in
// whole by Commit(), so the target is at every moment either the previous result or the new
// one. Only lyap's own files of this kind (`outputs`) are replaced; anything else in the
// target (the user's notes, a simulation written into it) is carried into the new one. A
// lock file beside the target (".NAME.lyap-lock") keeps a second writer out, and the strays
// of a killed run (NAME.tmp-PID, NAME.old.tmp-PID) are recovered or removed.
class AtomicDirectory {
 public:
  // Refuses (InputError) a target that exists and is not a directory, or that is a
  // non-empty directory without `marker`, the file every output of this kind holds
  // (model.json for a training run), and a target another lyap process is writing.
  // `outputs`: the names of lyap's files of this kind, exact or with one '*'
  // ("figure_*.png"); the marker must be one of them. Missing parent directories are created.
  AtomicDirectory(std::filesystem::path target, const std::string& marker,
                  std::vector<std::string> outputs);
  // Removes the staging directory unless committed: a failed run leaves the target as it was.
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  // Where to write the files before Commit().
  const std::filesystem::path& staging() const { return staging_; }
  // Carries the user's files over, then swaps the staged directory in (renameat2 with
  // RENAME_EXCHANGE when a target exists: no moment without one) and removes the old one.
  void Commit();

 private:
  bool IsOutput(const std::string& name) const;
  // Moves the entries of `from` that are not lyap outputs into `to`, unless `to` has one of
  // that name already.
  void MoveUserEntries(const std::filesystem::path& from, const std::filesystem::path& to) const;
  // Under the lock: strays of runs that died are removed, the user's files in them put back.
  void RecoverStrays(const std::filesystem::path& absolute_target);

  std::filesystem::path target_;
  std::filesystem::path staging_;
  std::vector<std::string> outputs_;
  int lock_fd_ = -1;
  bool committed_ = false;
};

}  // namespace lyap
