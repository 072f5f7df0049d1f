#include "bench/results_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <map>

#include "core/base/error.h"
#include "core/io/json_reader.h"
#include "core/io/text_file.h"

namespace lyap::bench {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int64_t kMaxResultsFileBytes = int64_t(1) << 30;

ResultRecord ParseRecord(const std::string& line, const std::string& source) {
  ResultRecord r;
  r.source = source;
  r.json = ParseJson(line, source);
  if (!r.json.is_object()) throw InputError(source + ": a result must be a JSON object");
  try {
    r.bench_case = CaseFromJson(r.json.value("case", json()));
  } catch (const InputError& e) {
    throw InputError(StrCat(source, ": ", e.what()));
  }
  const json status = r.json.value("status", json());
  if (status != "ok" && status != "error")
    throw InputError(source + ": \"status\" must be \"ok\" or \"error\"");
  if (status == "ok" && !r.json.value("outcome", json()).is_object())
    throw InputError(source + ": a finished case needs its \"outcome\"");
  r.key = CaseKey(r.bench_case);
  return r;
}

void SyncDirectoryOf(const fs::path& path) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::vector<ResultRecord> ReadResults(const fs::path& path, bool missing_ok,
                                      IncompleteLine incomplete) {
  std::error_code ec;
  if (missing_ok && !fs::exists(path, ec)) return {};
  const std::string text = ReadTextFile(path, kMaxResultsFileBytes, "results file");
  std::vector<ResultRecord> out;
  size_t start = 0;
  for (int line = 1; start < text.size(); ++line) {
    const size_t end = text.find('\n', start);
    const std::string source = StrCat(path.string(), " line ", line);
    if (end == std::string::npos) {
      if (incomplete == IncompleteLine::kRefuse)
        throw InputError(source +
                         " has no newline: the last case of a run killed while "
                         "writing it; `lyap_bench run` with the same file drops it and "
                         "runs that case again");
      std::cerr << "lyap_bench: " << source
                << " is incomplete (a run killed while writing it); dropped, its case runs "
                   "again\n";
      fs::resize_file(path, start);
      break;
    }
    const std::string body = text.substr(start, end - start);
    if (body.find_first_not_of(" \t\r") == std::string::npos)
      throw InputError(source + " is empty");
    out.push_back(ParseRecord(body, source));
    start = end + 1;
  }
  return out;
}

void AppendResult(const fs::path& path, const json& record) {
  const std::string line = record.dump() + "\n";
  std::error_code ec;
  const bool existed = fs::exists(path, ec);
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    throw InputError(
        StrCat("cannot open the results file ", path.string(), ": ", std::strerror(errno)));
  // One write for the whole line (O_APPEND puts it at the end as a unit); a short write is
  // continued, and the file ends in a newline only once the line is complete.
  size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      throw InputError(
          StrCat("cannot append to the results file ", path.string(), ": ", std::strerror(err)));
    }
    done += static_cast<size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced)
    throw InputError(
        StrCat("cannot sync the results file ", path.string(), ": ", std::strerror(errno)));
  if (!existed) SyncDirectoryOf(path);
}

json RecordOutcome(const json& record) {
  json out = json::object();
  for (const char* key : {"status", "error", "outcome"})
    if (record.contains(key)) out[key] = record.at(key);
  return out;
}

std::vector<ResultRecord> MergeResults(const std::vector<std::vector<ResultRecord>>& files) {
  std::vector<ResultRecord> out;
  std::map<std::string, size_t> index;
  for (const auto& records : files)
    for (const ResultRecord& r : records) {
      const auto [it, fresh] = index.emplace(r.key, out.size());
      if (fresh) {
        out.push_back(r);
        continue;
      }
      const ResultRecord& first = out[it->second];
      if (RecordOutcome(first.json) != RecordOutcome(r.json))
        throw InputError(StrCat("the case ", CaseLabel(r.bench_case), " is in ", first.source,
                                " and in ", r.source, " with different outcomes"));
    }
  return out;
}

}  // namespace lyap::bench
