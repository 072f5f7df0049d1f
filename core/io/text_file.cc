#include "core/io/text_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>

#include "core/base/error.h"

namespace lyap {

std::string ReadTextFile(const std::filesystem::path& path, int64_t max_bytes,
                         const std::string& what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(StrCat("the ", what, " '", path.string(), "' is a directory, not a file"));
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InputError(
        StrCat("cannot read the ", what, " '", path.string(), "': ", std::strerror(errno)));
  // In chunks, so a device or pipe without a size is bounded too.
  std::string text;
  char chunk[1 << 16];
  while (in) {
    in.read(chunk, sizeof chunk);
    text.append(chunk, static_cast<size_t>(in.gcount()));
    if (static_cast<int64_t>(text.size()) > max_bytes)
      throw InputError(StrCat("the ", what, " '", path.string(), "' is larger than ",
                              max_bytes >> 20, " MiB, more than any ", what,
                              " lyap writes; is it the right file?"));
  }
  if (in.bad())
    throw InputError(
        StrCat("cannot read the ", what, " '", path.string(), "': ", std::strerror(errno)));
  return text;
}

}  // namespace lyap
