#include "core/io/atomic_file.h"

#include <fcntl.h>
#include <stdio.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "core/base/error.h"

namespace lyap {

namespace fs = std::filesystem;

namespace {
std::string PidSuffix() { return ".tmp-" + std::to_string(::getpid()); }
}  // namespace

void RequireWritableFilePath(const fs::path& path) {
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(parent))
    throw InputError("cannot write '" + path.string() + "': directory '" + parent.string() +
                     "' does not exist");
  if (fs::is_directory(path))
    throw InputError("cannot write '" + path.string() +
                     "': it is a directory; give a file name (e.g. " +
                     (path / "certificate.json").string() + ")");
}

void WriteFileAtomically(const fs::path& path, const std::string& content) {
  RequireWritableFilePath(path);
  const fs::path tmp = path.string() + PidSuffix();
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("cannot write '" + tmp.string() + "': " + std::strerror(errno));
    out << content;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InputError("failed writing '" + tmp.string() + "' (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();  // before remove() reuses ec
    fs::remove(tmp, ec);
    throw InputError("cannot rename into '" + path.string() + "': " + why);
  }
}

fs::path WriteRescueCopy(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<fs::path> places;
  if (const char* dir = std::getenv("TMPDIR"); dir && *dir) places.emplace_back(dir);
  places.emplace_back("/tmp");
  places.emplace_back("/dev/shm");
  if (const char* home = std::getenv("HOME"); home && *home) places.emplace_back(home);
  for (const fs::path& place : places) {
    std::error_code ec;
    if (!fs::is_directory(place, ec)) continue;
    for (int k = 0; k < 100; ++k) {
      const fs::path dir = place / StrCat("lyap-rescued-", ::getpid(), "-", k);
      if (!fs::create_directory(dir, ec)) {
        if (ec) break;  // not writable here: the next place
        continue;       // exists: the next name
      }
      try {
        for (const auto& [name, contents] : files) WriteFileAtomically(dir / name, contents);
        return dir;
      } catch (const std::exception&) {
        fs::remove_all(dir, ec);
        break;
      }
    }
  }
  return {};
}

namespace {

bool NameMatches(const std::string& name, const std::string& pattern) {
  const size_t star = pattern.find('*');
  if (star == std::string::npos) return name == pattern;
  const std::string head = pattern.substr(0, star), tail = pattern.substr(star + 1);
  return name.size() >= head.size() + tail.size() && name.compare(0, head.size(), head) == 0 &&
         name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
}

// A stray of this target: NAME + infix + a process id, nothing else (so that the strays of a
// target named, say, NAME.old are not taken for NAME's).
bool IsStrayOf(const std::string& entry, const std::string& name, const std::string& infix) {
  const std::string head = name + infix;
  return entry.size() > head.size() && entry.compare(0, head.size(), head) == 0 &&
         entry.find_first_not_of("0123456789", head.size()) == std::string::npos;
}

}  // namespace

AtomicDirectory::AtomicDirectory(fs::path target, const std::string& marker,
                                 std::vector<std::string> outputs)
    : target_(std::move(target)), outputs_(std::move(outputs)) {
  if (target_.empty()) throw InputError("the output directory name is empty");
  if (!IsOutput(marker)) throw std::logic_error("the marker must be one of the outputs");
  const fs::path absolute = fs::absolute(target_).lexically_normal();
  const fs::path parent = absolute.parent_path();
  const std::string name = absolute.filename().string();
  if (name.empty() || name == "." || name == "..")
    throw InputError("the output directory '" + target_.string() + "' has no name of its own");
  std::error_code ec;
  fs::create_directories(parent, ec);  // like mkdir -p for the parents
  if (!fs::is_directory(parent))
    throw InputError("cannot create '" + target_.string() + "': cannot create directory '" +
                     parent.string() + "'");
  const fs::path lock = parent / ("." + name + ".lyap-lock");
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0)
    throw InputError("cannot create the lock file '" + lock.string() +
                     "': " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw InputError("another lyap run is writing '" + target_.string() + "' (it holds " +
                     lock.string() + "); wait for it or choose another --out");
  }
  RecoverStrays(absolute);
  if (fs::exists(target_)) {
    if (!fs::is_directory(target_))
      throw InputError("output '" + target_.string() + "' exists and is not a directory");
    if (!fs::is_empty(target_) && !fs::exists(target_ / marker))
      throw InputError("output directory '" + target_.string() + "' is not empty and is not a " +
                       "lyap output of this kind (no " + marker + "); refusing to replace it");
  }
  staging_ = absolute.string() + PidSuffix();
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec) || ec)
    throw InputError("cannot create '" + staging_.string() + "': " + ec.message());
}

AtomicDirectory::~AtomicDirectory() {
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the lock; the file stays for the next run
}

void AtomicDirectory::MoveUserEntries(const fs::path& from, const fs::path& to) const {
  std::error_code ec;
  if (!fs::is_directory(from, ec)) return;
  for (const fs::directory_entry& e : fs::directory_iterator(from, ec)) {
    const std::string name = e.path().filename().string();
    if (IsOutput(name) || fs::exists(to / name)) continue;
    fs::rename(e.path(), to / name, ec);
    if (ec)
      throw InputError("cannot carry '" + e.path().string() + "' over into '" + to.string() +
                       "': " + ec.message() + "; nothing was replaced");
  }
}

bool AtomicDirectory::IsOutput(const std::string& name) const {
  for (const std::string& pattern : outputs_)
    if (NameMatches(name, pattern)) return true;
  return false;
}

void AtomicDirectory::RecoverStrays(const fs::path& absolute) {
  const std::string name = absolute.filename().string();
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(absolute.parent_path(), ec)) {
    if (!e.is_directory()) continue;
    const std::string entry = e.path().filename().string();
    // We hold the lock, so whoever left a staging directory is gone: the user's files in it
    // go back into the target, the rest is an unfinished result.
    if (IsStrayOf(entry, name, ".tmp-")) {
      if (fs::exists(absolute)) MoveUserEntries(e.path(), absolute);
      fs::remove_all(e.path(), ec);
    } else if (IsStrayOf(entry, name, ".old.tmp-") && !fs::exists(absolute)) {
      // A result an older lyap moved aside before it was killed: the last complete one.
      fs::rename(e.path(), absolute, ec);
    }
  }
}

void AtomicDirectory::Commit() {
  std::error_code ec;
  const bool had_old = fs::exists(target_);
  if (!had_old) {
    fs::rename(staging_, target_, ec);
    if (ec)
      throw InputError("cannot move the results into '" + target_.string() + "': " + ec.message());
    committed_ = true;
    return;
  }
  // The user's files go into the new result first; a failure before the swap puts them back
  // and leaves the target as it was (the lock keeps others out meanwhile).
  auto put_back = [&] {
    try {
      MoveUserEntries(staging_, target_);
    } catch (const InputError&) {
      committed_ = true;  // keep the staging directory: it holds some of the user's files
      throw InputError("could not put the files back from '" + staging_.string() + "' into '" +
                       target_.string() + "'; move them by hand");
    }
  };
  try {
    MoveUserEntries(target_, staging_);
  } catch (const InputError&) {
    put_back();
    throw;
  }
  if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
    const std::string why = std::strerror(errno);
    put_back();
    throw InputError("cannot swap the results into '" + target_.string() + "': " + why +
                     "; the previous result is as it was");
  }
  committed_ = true;
  fs::remove_all(staging_, ec);  // now the previous result
}

}  // namespace lyap
