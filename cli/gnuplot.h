#pragma once
// Running gnuplot (gnuplot-nox): a private scratch directory for a script and its data, quoting
// text for a script, and one run whose failure is returned in words. Used by the figures of
// `lyap train --plot` / `lyap plot` (cli/figures.h) and the benchmark report's plots.
#include <filesystem>
#include <string>
#include <vector>

namespace lyap {

// A fresh directory under the system's temporary directory, removed with everything in it
// when this object goes.
class ScratchDirectory {
 public:
  ScratchDirectory();  // throws InputError when it cannot be made
  ~ScratchDirectory();
  ScratchDirectory(const ScratchDirectory&) = delete;
  ScratchDirectory& operator=(const ScratchDirectory&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// A gnuplot double-quoted string (where \n is a line break).
std::string GnuplotQuote(const std::string& text);

// Runs `gnuplot script` with its stderr in `errors`; "" on success, else why it failed
// (gnuplot missing, or its messages).
std::string RunGnuplot(const std::filesystem::path& script, const std::filesystem::path& errors);

// Copies each of `names` from `from` into `to` atomically (core/io/atomic_file.h) and returns
// the written paths; InputError when gnuplot did not write one of them.
std::vector<std::filesystem::path> CopyGnuplotOutputs(const std::filesystem::path& from,
                                                      const std::vector<std::string>& names,
                                                      const std::filesystem::path& to);

}  // namespace lyap
