#include "cli/gnuplot.h"

#include <stdlib.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/base/error.h"
#include "core/io/atomic_file.h"

namespace lyap {

namespace fs = std::filesystem;

ScratchDirectory::ScratchDirectory() {
  std::string pattern = (fs::temp_directory_path() / "lyap-plot-XXXXXX").string();
  if (!mkdtemp(pattern.data())) throw InputError("cannot create a temporary directory for gnuplot");
  path_ = pattern;
}

ScratchDirectory::~ScratchDirectory() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::string GnuplotQuote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string RunGnuplot(const fs::path& script, const fs::path& errors) {
  const std::string command = "gnuplot '" + script.string() + "' 2> '" + errors.string() + "'";
  const int status = std::system(command.c_str());
  if (status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0) return "";
  std::ifstream f(errors);
  std::stringstream text;
  text << f.rdbuf();
  if (status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 127)
    return "gnuplot is not installed (Debian: apt-get install gnuplot-nox)";
  return "gnuplot failed: " + text.str();
}

std::vector<fs::path> CopyGnuplotOutputs(const fs::path& from,
                                         const std::vector<std::string>& names,
                                         const fs::path& to) {
  std::vector<fs::path> written;
  for (const std::string& name : names) {
    std::ifstream f(from / name, std::ios::binary);
    if (!f) throw InputError(StrCat("gnuplot wrote no ", name));
    std::stringstream bytes;
    bytes << f.rdbuf();
    WriteFileAtomically(to / name, bytes.str());
    written.push_back(to / name);
  }
  return written;
}

}  // namespace lyap
