#pragma once
// Reading an input file whole, with a bound: a file of lyap's formats is at most a few MB,
// and without a bound `lyap verify /dev/zero` would read until memory runs out.
#include <cstdint>
#include <filesystem>
#include <string>

namespace lyap {

// Caps per kind of input, bytes.
inline constexpr int64_t kMaxModelFileBytes = int64_t(256) << 20;
inline constexpr int64_t kMaxCertificateFileBytes = int64_t(256) << 20;
inline constexpr int64_t kMaxBoxListFileBytes = int64_t(4) << 30;
inline constexpr int64_t kMaxConfigFileBytes = int64_t(16) << 20;

// The contents of `path`. Throws InputError naming `what` and the path when it cannot be
// opened, is a directory, or holds more than max_bytes.
std::string ReadTextFile(const std::filesystem::path& path, int64_t max_bytes,
                         const std::string& what);

}  // namespace lyap
