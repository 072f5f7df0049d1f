#pragma once
// Outputs are never half-written: files go to a temporary name and are renamed into place;
// a directory of outputs is assembled beside its target and swapped in on Commit().
#include <filesystem>
#include <string>

namespace lyap {

// Writes `content` to `path` via `path.tmp-<pid>` and rename(2). Throws InputError if the
// directory is missing or not writable.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& content);

class AtomicDirectory {
 public:
  // Refuses (InputError) a target that exists and is not a directory, or that is a
  // non-empty directory without `marker`, the file every output of this kind holds
  // (model.json for a training run): it would be replaced. Missing parent directories are
  // created.
  AtomicDirectory(std::filesystem::path target, const std::string& marker);
  // Removes the staging directory unless committed: a failed run leaves the target as it was.
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  // Where to write the files before Commit().
  const std::filesystem::path& staging() const { return staging_; }
  // Replaces the target by the staged directory (the previous one is removed afterwards).
  void Commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

}  // namespace lyap
