#include "core/io/atomic_file.h"

#include <unistd.h>

#include <fstream>

#include "core/base/error.h"

namespace lyap {

namespace fs = std::filesystem;

namespace {
std::string PidSuffix() { return ".tmp-" + std::to_string(::getpid()); }
}  // namespace

void WriteFileAtomically(const fs::path& path, const std::string& content) {
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(parent))
    throw InputError("cannot write '" + path.string() + "': directory '" + parent.string() +
                     "' does not exist");
  const fs::path tmp = path.string() + PidSuffix();
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("cannot write '" + tmp.string() + "'");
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
    fs::remove(tmp, ec);
    throw InputError("cannot rename into '" + path.string() + "': " + ec.message());
  }
}

AtomicDirectory::AtomicDirectory(fs::path target, const std::string& marker)
    : target_(std::move(target)) {
  if (target_.empty()) throw InputError("the output directory name is empty");
  if (fs::exists(target_)) {
    if (!fs::is_directory(target_))
      throw InputError("output '" + target_.string() + "' exists and is not a directory");
    if (!fs::is_empty(target_) && !fs::exists(target_ / marker))
      throw InputError("output directory '" + target_.string() + "' is not empty and is not a " +
                       "lyap output of this kind (no " + marker + "); refusing to replace it");
  }
  const fs::path parent = fs::absolute(target_).parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);  // like mkdir -p for the parents
  if (!fs::is_directory(parent))
    throw InputError("cannot create '" + target_.string() + "': cannot create directory '" +
                     parent.string() + "'");
  staging_ = fs::absolute(target_).string() + PidSuffix();
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec) || ec)
    throw InputError("cannot create '" + staging_.string() + "': " + ec.message());
}

AtomicDirectory::~AtomicDirectory() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void AtomicDirectory::Commit() {
  const fs::path old = fs::absolute(target_).string() + ".old" + PidSuffix();
  std::error_code ec;
  const bool had_old = fs::exists(target_);
  if (had_old) {
    fs::rename(target_, old, ec);
    if (ec) throw InputError("cannot move '" + target_.string() + "' aside: " + ec.message());
  }
  fs::rename(staging_, target_, ec);
  if (ec) {
    if (had_old) fs::rename(old, target_, ec);
    throw InputError("cannot move the results into '" + target_.string() + "'");
  }
  committed_ = true;
  if (had_old) fs::remove_all(old, ec);
}

}  // namespace lyap
