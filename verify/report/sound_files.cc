#include "verify/report/sound_files.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/base/error.h"
#include "core/base/version.h"
#include "core/io/atomic_file.h"
#include "core/io/model_io.h"
#include "verify/report/certificate_json.h"

namespace lyap {

nlohmann::json SoundCertificateJson(const Model& model, const SoundCertificate& c,
                                    const SoundCertificateOptions& o) {
  const SoundVerificationSummary& d = c.decrease;
  nlohmann::json failed = nlohmann::json::array();
  for (size_t i = 0; i < d.failed.size() && i < 20; ++i)
    failed.push_back({{"lo", ToJson(d.failed[i].lo)},
                      {"hi", ToJson(d.failed[i].hi)},
                      {"centre", ToJson(d.failed[i].centre)},
                      {"vdot_centre", JsonNumber(d.failed[i].vdot_centre)},
                      {"counterexample", d.failed[i].counterexample}});
  nlohmann::json local = {{"equilibrium", c.local.equilibrium},
                          {"equilibrium_note", c.local.equilibrium_note},
                          {"proven", c.local.proven},
                          {"cube_half_width", JsonNumber(c.local.radius)},
                          {"direction_pieces", c.local.pieces},
                          {"method", c.local.method},
                          {"reason", c.local.reason}};
  if (c.local.hessian.size() > 0) {
    local["hessian_at_equilibrium"] = ToJson(c.local.hessian);
    local["jacobian_at_equilibrium"] = ToJson(c.local.jacobian);
  }
  if (c.local.has_second_order)
    local["second_order"] = {
        {"null_direction_dHAd", JsonNumber(c.local.sontag_null_direction)},
        {"eps_form_max_eigenvalue", JsonNumber(c.local.eps_form_max_eigenvalue)},
        {"note", "floating point at s*, a diagnostic: the sector test is the proof"}};
  return {
      {"lyap_version", LyapVersion()},
      {"verifier", "sound"},
      {"verdict", SoundVerdictName(c.verdict)},
      {"verified", c.proven},
      {"rho", JsonNumber(c.rho)},
      {"rho_wanted", JsonNumber(o.rho)},
      {"statement", c.statement},
      {"model_hash", ModelHash(model)},
      {"model_hash_method", kModelHashMethod},
      {"arithmetic",
       "IEEE double, round to nearest, every bound widened outward (2 ulps for + - * /, exact "
       "results kept exact via "
       "fma/TwoSum error terms); libm exp, log, log1p, sin, cos, tanh widened by 16 ulps (glibc "
       "documents <= 2-3 ulps; "
       "an assumption, libm is not certified)"},
      {"system",
       {{"name", model.problem.system->name()},
        {"parameters", model.problem.system->parameters()}}},
      {"clf", model.clf->kind()},
      {"controller", model.controller->kind()},
      {"boundary",
       {{"v_lower_bound", JsonNumber(c.boundary.lower_bound)},
        {"v_upper_bound", JsonNumber(c.boundary.upper_bound)},
        {"argmin", ToJson(c.boundary.argmin)},
        {"boxes", c.boundary.boxes},
        {"relative_gap", o.boundary.relative_gap},
        {"box_limit_reached", c.boundary.box_limit_reached},
        {"time_limit_reached", c.boundary.time_limit_reached}}},
      {"decrease",
       {{"cube_half_width", JsonNumber(d.ball_radius)},
        {"vdot_bound", d.vdot_bound},
        {"boxes_evaluated", d.boxes},
        {"proven_leaves", d.proven_leaves},
        {"outside_leaves", d.outside_leaves},
        {"cube_leaves", d.ball_leaves},
        {"delta", JsonNumber(d.delta)},
        {"smallest_proven_half_width", JsonNumber(d.smallest_half_width)},
        {"failed_boxes", d.failed.size()},
        {"counterexamples", d.counterexamples},
        {"failed", failed},
        {"min_half_width", o.boxes.min_half_width},
        {"initial_cells", d.initial_cells},
        {"mean_value_form", o.boxes.mean_value},
        {"slices", o.boxes.slices},
        {"second_order_form", o.boxes.second_order},
        {"box_limit_reached", d.box_limit_reached},
        {"time_limit_reached", d.time_limit_reached},
        {"max_boxes", o.boxes.max_boxes},
        {"memory_limit_reached", d.memory_limit_reached},
        {"level_boxes", d.level_boxes},
        {"max_seconds", JsonNumber(o.boxes.max_seconds)}}},
      {"local", local},
      {"v_max_on_cube", JsonNumber(c.v_max_on_ball)},
      {"level_rounds", c.rounds},
      {"seconds", c.seconds},
  };
}

namespace {

constexpr const char* kProofBoxesFormat = "# lyap sound proof boxes v2";

char VerdictLetter(ProofLeaf::Verdict v) {
  switch (v) {
    case ProofLeaf::Verdict::kProven:
      return 'P';
    case ProofLeaf::Verdict::kOutside:
      return 'O';
    case ProofLeaf::Verdict::kBall:
      return 'B';
    case ProofLeaf::Verdict::kFailed:
      return 'F';
  }
  return 'F';
}

}  // namespace

void WriteProofBoxes(const std::filesystem::path& path, const ProofBoxesHeader& h,
                     const std::vector<ProofLeaf>& leaves) {
  std::string text =
      std::string(kProofBoxesFormat) +
      ": cell, path (hex byte per halving: 2 j lower, 2 j + 1 upper half of dimension j; - for "
      "none), verdict (P proven, O outside {V <= rho}, B inside the cube), bound\n";
  char line[512];
  std::snprintf(
      line, sizeof line,
      "model_hash %s\nsystem %s\nrho %.17g\nball_radius %.17g\ninitial_cells %d\nmean_value %d\n"
      "second_order %d\nmin_half_width %.17g\nleaves %zu\n",
      h.model_hash.c_str(), h.system.c_str(), h.rho, h.options.ball_radius, h.options.initial_cells,
      h.options.mean_value ? 1 : 0, h.options.second_order ? 1 : 0, h.options.min_half_width,
      leaves.size());
  text += line;
  for (const ProofLeaf& leaf : leaves) {
    std::string hex;
    for (char c : leaf.path) {
      char b[3];
      std::snprintf(b, sizeof b, "%02x", static_cast<unsigned char>(c));
      hex += b;
    }
    std::snprintf(line, sizeof line, "%" PRId64 " %s %c %.17g\n", leaf.cell,
                  hex.empty() ? "-" : hex.c_str(), VerdictLetter(leaf.verdict), leaf.bound);
    text += line;
  }
  WriteFileAtomically(path, text);
}

std::vector<ProofLeaf> ReadProofBoxes(const std::filesystem::path& path, ProofBoxesHeader& h) {
  if (std::filesystem::is_directory(path))
    throw InputError(StrCat("the box list ", path.string(), " is a directory"));
  std::ifstream in(path);
  if (!in) throw InputError(StrCat("cannot read the box list ", path.string()));
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(path, ec);
  return ParseProofBoxes(in, path.string(), ec ? 0 : static_cast<int64_t>(bytes), h);
}

namespace {

// The lines of a box list, with errors that name the file and the line.
class BoxListReader {
 public:
  BoxListReader(std::istream& in, std::string name) : in_(in), name_(std::move(name)) {}

  [[noreturn]] void Fail(const std::string& why) const {
    throw InputError(StrCat(name_, ":", number_, ": ", why));
  }
  // The first line names the format: v1 lists (2^n children per split) read differently.
  void ReadFormatLine() {
    if (!std::getline(in_, line_) || line_.rfind(kProofBoxesFormat, 0) != 0)
      throw InputError(StrCat(name_, ":1: not a box list of this lyap (expected '",
                              kProofBoxesFormat,
                              "'; a list of an older format must be proven again)"));
    ++number_;
  }
  // The next line that is not a comment.
  std::istringstream Next() {
    if (held_) {
      held_ = false;
      return std::istringstream(line_);
    }
    do {
      if (!std::getline(in_, line_)) Fail("unexpected end of file");
      ++number_;
    } while (!line_.empty() && line_[0] == '#');
    return std::istringstream(line_);
  }
  // The value of a "KEY VALUE" line.
  std::string Field(const char* key) {
    std::istringstream s = Next();
    return ValueOf(key, s);
  }
  // The value of a "KEY VALUE" line that lists written before the key existed lack: `absent`
  // when the next line is another one (which the next read then gets).
  std::string OptionalField(const char* key, const std::string& absent) {
    std::istringstream s = Next();
    std::string k;
    if (s >> k && k == key) {
      std::istringstream again(line_);
      return ValueOf(key, again);
    }
    held_ = true;  // the next Next() returns this line again
    return absent;
  }
  double Number(const std::string& text) const {
    size_t used = 0;
    double x = 0.0;
    try {
      x = std::stod(text, &used);
    } catch (const std::exception&) {
      Fail(StrCat("'", text, "' is not a number"));
    }
    if (used != text.size() || !std::isfinite(x))
      Fail(StrCat("'", text, "' is not a finite number"));
    return x;
  }
  // A whole number in [lo, hi] (converted only once it is known to fit).
  int64_t Integer(const std::string& text, double lo, double hi, const char* what) const {
    const double x = Number(text);
    if (x < lo || x > hi || x != std::floor(x))
      Fail(StrCat("bad ", what, " '", text, "' (a whole number in [", lo, ", ", hi, "])"));
    return static_cast<int64_t>(x);
  }
  // One "CELL PATH VERDICT BOUND" line.
  void Leaf(ProofLeaf& leaf) {
    std::istringstream s = Next();
    std::string cell, hex, verdict, bound, extra;
    if (!(s >> cell >> hex >> verdict >> bound) || (s >> extra))
      Fail("expected 'CELL PATH VERDICT BOUND'");
    leaf.cell = Integer(cell, 0, 0x1p62, "cell index");
    if (hex != "-") {
      if (hex.size() % 2 != 0 || hex.find_first_not_of("0123456789abcdef") != std::string::npos)
        Fail("bad path");
      for (size_t i = 0; i < hex.size(); i += 2)
        leaf.path.push_back(static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16)));
    }
    if (verdict == "P")
      leaf.verdict = ProofLeaf::Verdict::kProven;
    else if (verdict == "O")
      leaf.verdict = ProofLeaf::Verdict::kOutside;
    else if (verdict == "B")
      leaf.verdict = ProofLeaf::Verdict::kBall;
    else
      Fail("verdict must be P, O or B");
    leaf.bound = Number(bound);
  }

 private:
  std::string ValueOf(const char* key, std::istringstream& s) const {
    std::string k, value, extra;
    if (!(s >> k >> value) || k != key || (s >> extra)) Fail(StrCat("expected '", key, " VALUE'"));
    return value;
  }

  std::istream& in_;
  const std::string name_;
  std::string line_;
  int number_ = 0;
  bool held_ = false;  // line_ was read ahead by OptionalField
};

}  // namespace

std::vector<ProofLeaf> ParseProofBoxes(std::istream& in, const std::string& name, int64_t bytes,
                                       ProofBoxesHeader& h) {
  BoxListReader r(in, name);
  r.ReadFormatLine();
  h.model_hash = r.Field("model_hash");
  h.system = r.Field("system");
  h.rho = r.Number(r.Field("rho"));
  h.options.ball_radius = r.Number(r.Field("ball_radius"));
  h.options.initial_cells =
      static_cast<int>(r.Integer(r.Field("initial_cells"), 0, 4096, "initial_cells"));
  h.options.mean_value = r.Number(r.Field("mean_value")) != 0.0;
  h.options.second_order = r.Number(r.OptionalField("second_order", "0")) != 0.0;
  h.options.min_half_width = r.Number(r.Field("min_half_width"));
  const double count = r.Number(r.Field("leaves"));
  if (count < 0 || count > 1e9 || count != std::floor(count)) r.Fail("bad leaf count");
  // Every leaf line takes at least 8 bytes ("0 - P 0\n"): a count the file cannot hold is
  // refused before anything is allocated for it.
  if (bytes > 0 && count > static_cast<double>(bytes) / 8.0)
    r.Fail(StrCat("the header promises ", static_cast<int64_t>(count),
                  " leaves, more than a file of ", bytes, " bytes can hold"));
  std::vector<ProofLeaf> leaves;
  leaves.reserve(static_cast<size_t>(std::min(count, 1e6)));
  for (int64_t i = 0; i < static_cast<int64_t>(count); ++i) r.Leaf(leaves.emplace_back());
  return leaves;
}

}  // namespace lyap
