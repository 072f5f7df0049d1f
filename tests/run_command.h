#pragma once
// Runs a command line through the shell and returns its exit status and its output (stdout and
// stderr together): the tests that drive the real binaries as a user would.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace lyap::testing {

struct CommandResult {
  int code;            // exit status, -1 when killed by a signal
  std::string output;  // stdout and stderr
};

inline CommandResult RunCommand(const std::string& command_line) {
  const std::string cmd = command_line + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  std::string out;
  std::array<char, 4096> buf;
  size_t got;
  while ((got = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), got);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace lyap::testing
