// The lyap front end as a user meets it: exit codes, messages, outputs on disk.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/run_command.h"
#include "tests/scratch_directory.h"
#include "verify/sound/sound_verifier.h"

namespace {

namespace fs = std::filesystem;

using Result = lyap::testing::CommandResult;

Result RunLyap(const std::string& args, const char* binary = LYAP_BINARY) {
  return lyap::testing::RunCommand(std::string(binary) + " " + args);
}

class CliTest : public lyap::testing::ScratchDirectoryTest {
 protected:
  std::string Path(const std::string& name) const { return Scratch(name).string(); }
  // The LQR baseline on the pendulum at a coarse grid, into lqr/ (a model in a second); the
  // exit code.
  int TrainLqrModel() const {
    return RunLyap(
               "train --system pendulum --method lqr --set verify_spacing=0.05 "
               "--set random_points=0 --quiet --no-sound --out " +
               Path("lqr"))
        .code;
  }
};

// Fast settings for runs inside the test suite.
const char* kCoarse =
    " --set learn_spacing=0.1 --set check_spacing=0.05 --set verify_spacing=0.02"
    " --set hidden=16,16 --set output_dim=8 --set grow_epochs=10 --quiet";

void ExpectError(const Result& r, const std::string& needle) {
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.code, 3) << r.output;  // an error, not a "not certified" verdict
  EXPECT_NE(r.output.find(needle), std::string::npos) << "expected '" << needle << "' in:\n"
                                                      << r.output;
  EXPECT_EQ(r.output.find("terminate"), std::string::npos) << r.output;  // no crash
}

TEST_F(CliTest, HelpOnEverySubcommand) {
  for (const std::string sub : {"", "systems ", "train ", "verify "}) {
    const Result r = RunLyap(sub + "--help");
    EXPECT_EQ(r.code, 0) << sub << r.output;
    EXPECT_NE(r.output.find("Usage"), std::string::npos) << r.output;
  }
  const Result sys = RunLyap("systems");
  EXPECT_EQ(sys.code, 0);
  EXPECT_NE(sys.output.find("path_following"), std::string::npos);
  EXPECT_NE(sys.output.find("paper's cases: 0.5, 0.8, 1, 1.2, 1.5"), std::string::npos)
      << sys.output;
  // hcw's settings all follow from its shape (train/methods/problem_defaults.h).
  EXPECT_NE(sys.output.find("training defaults from its shape: q1=0.5 margin_b=0.02"),
            std::string::npos)
      << sys.output;
  EXPECT_NE(sys.output.find("its own training defaults: none"), std::string::npos);
  // A method's own settings for a system, the final value of each (nlc sets alpha twice).
  EXPECT_NE(sys.output.find("ours here also: attempts=2"), std::string::npos) << sys.output;
  EXPECT_NE(sys.output.find("nlc_train_gain=false nlc_tune_alpha=4"), std::string::npos);
  EXPECT_EQ(sys.output.find("nlc_tune_alpha=6 nlc_w_origin=1 nlc_w_grad_origin=0 "
                            "overlooked_radius=0.2 nlc_train_gain"),
            std::string::npos);
}

// Beyond two states (HCW: 4 states, 2 inputs; the quadrotor: 6 and 2), short runs through the
// whole CLI: the certificate is the sampled check plus its refutation, never a grid's
// "VERIFIED", and its exit code agrees with it; verify, simulate and plot accept the model.
TEST_F(CliTest, HigherDimensionalSystemsTrainVerifySimulateAndPlot) {
  const char* kShortPoints =
      " --set learn_points=2048 --set check_points=20000 --set verify_points=100000"
      " --set hidden=16,16 --set output_dim=8 --set max_epochs=40 --set grow_epochs=10"
      " --set max_seconds=20 --simulations 8 --coverage 12 --starts 16 --sound-max-seconds 20"
      " --quiet";
  for (const std::string system : {"hcw", "quadrotor2d"}) {
    SCOPED_TRACE(system);
    const std::string dir = Path(system);
    const Result r = RunLyap("train --system " + system + " --out " + dir + kShortPoints);
    ASSERT_TRUE(r.code == 0 || r.code == 3) << r.output;
    EXPECT_EQ(r.output.find("VERIFIED"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("ROA volume"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("ROA area"), std::string::npos) << r.output;
    // The sound check runs inside train up to 6 states, on the first model the refutation
    // accepts (so only when one was accepted).
    if (r.code == 0) {
      EXPECT_NE(r.output.find("sound verifier: "), std::string::npos) << r.output;
    }
    std::ifstream in(dir + "/certificate.json");
    const nlohmann::json cert = nlohmann::json::parse(in);
    // A quick check that ran out of time or boxes says how to run a longer proof, unless it
    // found true counterexamples.
    if (fs::exists(dir + "/sound_certificate.json")) {
      std::ifstream sound_in(dir + "/sound_certificate.json");
      const nlohmann::json sc = nlohmann::json::parse(sound_in);
      const nlohmann::json& d = sc["decrease"];
      const bool limited =
          d["time_limit_reached"].get<bool>() || d["box_limit_reached"].get<bool>();
      EXPECT_EQ(r.output.find("a longer proof: lyap verify DIR/model.json --verifier sound") !=
                    std::string::npos,
                limited && !sc["verified"].get<bool>() && d["counterexamples"].get<int64_t>() == 0)
          << r.output;
      // True counterexamples of the proof inside the sampled set refute it, whatever the
      // sampled check, the solver and the simulations found, and withdraw the claim by name,
      // also when the search refuted it first.
      if (d["counterexamples"].get<int64_t>() > 0) {
        EXPECT_EQ(r.code, 3) << r.output;
        EXPECT_NE(r.output.find("NOT certified: the sound verifier found"), std::string::npos)
            << r.output;
        EXPECT_NE(cert.value("withdrawn", "").find("true counterexamples"), std::string::npos);
        EXPECT_EQ(r.output.find("a longer proof:"), std::string::npos) << r.output;
        EXPECT_FALSE(cert["verified"].get<bool>());
      }
      // A proof within 1 % of the sampled level restates the sampled check at the proven
      // level, so the volume reported is the proven set's.
      if (sc["verified"].get<bool>() &&
          sc["rho"].get<double>() >= 0.99 * sc["rho_wanted"].get<double>()) {
        EXPECT_LE(cert["rho"].get<double>(), sc["rho"].get<double>()) << r.output;
        EXPECT_NE(r.output.find("its volume is the sampled estimate above"), std::string::npos)
            << r.output;
      }
    }
    // A level lowered past counterexamples near its top says so, in both places.
    EXPECT_EQ(cert.contains("level_lowered"), r.output.find("level lowered: ") != std::string::npos)
        << r.output;
    // The quadrotor's prior is the block-power prior over its two chains (its default); hcw's
    // linearisation is one block, and it has none. The report and the file say which.
    const std::string powers = cert["training"]["prior_powers"].get<std::string>();
    if (system == "quadrotor2d") {
      EXPECT_EQ(powers.rfind("p = 12, weight 100 over {x, theta, v_x, w} ", 0), 0u) << powers;
      EXPECT_NE(r.output.find("  block-power prior: p = 12"), std::string::npos) << r.output;
      std::ifstream model_in(dir + "/model.json");
      const nlohmann::json model = nlohmann::json::parse(model_in);
      EXPECT_GE(model["clf"]["prior_powers"]["forms"].size(), 2u);  // one or more per block
    } else {
      EXPECT_EQ(powers, "");
      EXPECT_EQ(r.output.find("block-power prior"), std::string::npos) << r.output;
    }
    EXPECT_EQ(cert["verifier"], "sampled");
    EXPECT_EQ(cert["points_checked"], 0);
    EXPECT_EQ(cert["random_points_checked"], 100000);
    EXPECT_EQ(cert["verified"].get<bool>(), r.code == 0) << r.output;
    if (cert["rho"].get<double>() > 0) {
      ASSERT_TRUE(cert.contains("refutation")) << r.output;
      const bool incomplete = !cert["refutation"]["incomplete"].get<std::string>().empty();
      EXPECT_TRUE(cert["refutation"]["simulation"]["starts"].get<int>() > 0 || incomplete);
      EXPECT_TRUE(!incomplete || !cert["verified"].get<bool>());
      EXPECT_EQ(cert["refutation"]["refuted"].get<bool>(),
                !cert["refutation"]["refuting_states"].empty());
      // The coverage from uniform starts in Omega, as --coverage asked, each start counted
      // once; a start inside the set that contradicts it refutes it.
      const nlohmann::json& coverage = cert["refutation"]["coverage"];
      EXPECT_EQ(coverage["starts"].get<int>(), 12);
      EXPECT_EQ(coverage["in_set"].get<int>() + coverage["outside_set"].get<int>(), 12);
      EXPECT_LE(coverage["converged_in_set"].get<int>(), coverage["in_set"].get<int>());
      if (coverage["contradictions"].get<int>() > 0) {
        EXPECT_TRUE(cert["refutation"]["refuted"].get<bool>());
      }
      EXPECT_NE(r.output.find("  coverage: "), std::string::npos) << r.output;
    }
    const Result v = RunLyap("verify " + dir +
                             "/model.json --points 50000 --starts 8 --simulations 8 "
                             "--coverage 0");
    EXPECT_TRUE(v.code == 0 || v.code == 3) << v.output;
    EXPECT_NE(v.output.find("sampled check"), std::string::npos) << v.output;
    EXPECT_EQ(v.output.find("  coverage: "), std::string::npos) << v.output;  // --coverage 0
    // Beyond two states the sound verifier's boundary bound stops at lyap train's 1e-3 gap
    // and its box limit is lyap train's 1e7, unless --boundary-gap and --max-boxes say
    // otherwise; the certificate records both.
    auto expect_limits = [&](const std::string& option, double gap, int64_t max_boxes) {
      const std::string out = dir + "/sound" + std::to_string(gap) + ".json";
      const Result sound = RunLyap("verify " + dir + "/model.json --verifier sound --quiet " +
                                   "--max-seconds 2 --out " + out + option);
      EXPECT_TRUE(sound.code == 0 || sound.code == 3) << sound.output;
      std::ifstream sound_in(out);
      const nlohmann::json written = nlohmann::json::parse(sound_in);
      EXPECT_EQ(written["boundary"]["relative_gap"].get<double>(), gap);
      EXPECT_EQ(written["decrease"]["max_boxes"].get<int64_t>(), max_boxes);
    };
    expect_limits("", 1e-3, lyap::kHighDimensionalMaxBoxes);
    if (system == "hcw") expect_limits(" --boundary-gap 1e-5 --max-boxes 123456", 1e-5, 123456);
    const Result sim =
        RunLyap("simulate " + dir + "/model.json --from box --n 4 --out " + dir + "/sim");
    EXPECT_TRUE(sim.code == 0 || sim.code == 3 || sim.code == 4) << sim.output;
    EXPECT_TRUE(fs::exists(dir + "/sim/trajectories.csv")) << sim.output;
    const Result plot = RunLyap("plot " + dir + "/model.json --out " + dir + "/fig");
    EXPECT_EQ(plot.code, 0) << plot.output;
    EXPECT_TRUE(fs::exists(dir + "/fig/figure_v.png")) << plot.output;
  }
}

TEST_F(CliTest, BadTrainInputs) {
  const std::string out = " --out " + Path("out");
  ExpectError(RunLyap("train --system acrobot" + out), "unknown system 'acrobot'");
  ExpectError(RunLyap("train --system pendulum --param mass=2" + out), "unknown parameter 'mass'");
  ExpectError(RunLyap("train --system pendulum --param m=nan" + out), "not finite");
  ExpectError(RunLyap("train --system pendulum --param m=heavy" + out), "not a number");
  // Strict numbers: no hex, no silent underflow, no wrap-around, no NaN through a check.
  ExpectError(RunLyap("train --system pendulum --param m=0x10" + out), "hexadecimal is refused");
  ExpectError(RunLyap("train --system path_following --param kappa=1e-400" + out),
              "outside the range of a double");
  ExpectError(RunLyap("train --system pendulum --set seed=-1" + out), "seed = -1 is outside");
  ExpectError(RunLyap("train --system pendulum --set hidden=1e12" + out), "width 1e12");
  EXPECT_EQ(RunLyap("train --system pendulum --seed 99999999999999999999" + out).code, 2);
  const Result nan_spacing = RunLyap("train --system pendulum --set verify_spacing=nan" + out);
  EXPECT_EQ(nan_spacing.code, 1) << nan_spacing.output;
  ExpectError(RunLyap("train --system pendulum --param m=-1" + out), "outside");
  ExpectError(RunLyap("train --system pendulum"), "needs --out");
  ExpectError(RunLyap("train --out " + Path("x")), "needs --system");
  ExpectError(RunLyap("train --system pendulum --set lr=-3" + out), "lr");
  ExpectError(RunLyap("train --system pendulum --set nonsense=1" + out), "unknown training option");
  WriteFile("domain.toml",
            "[system]\nname = \"pendulum\"\ndomain = { lo = [0.5, -4], hi = [4, 4] }\n");
  ExpectError(RunLyap("train --config " + Path("domain.toml") + out),
              "does not contain the equilibrium");
  WriteFile("bounds.toml",
            "[system]\nname = \"path_following\"\ninput_bounds = { lo = [2], hi = [5] }\n");
  ExpectError(RunLyap("train --config " + Path("bounds.toml") + out),
              "exclude the equilibrium input");
  WriteFile("broken.toml", "[system\nname = pendulum\n");
  ExpectError(RunLyap("train --config " + Path("broken.toml") + out), "line 1");
  WriteFile("typo.toml", "[trian]\nlr = 0.1\n");
  ExpectError(RunLyap("train --system pendulum --config " + Path("typo.toml") + out),
              "unknown table 'trian'");
  EXPECT_FALSE(fs::exists(Path("out")));  // nothing written by failed runs
  EXPECT_EQ(RunLyap("train --system pendulum --seed -4" + out).code, 2);  // usage error
}

TEST_F(CliTest, TrainVerifyAndNeverClobber) {
  const Result r =
      RunLyap("train --system pendulum --seed 12" + std::string(kCoarse) + " --out " + Path("run"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("VERIFIED"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not a proof between grid points"), std::string::npos);
  const auto cert = nlohmann::json::parse(Read(Path("run/certificate.json")));
  for (const char* key : {"verified", "verifier", "spacing", "points_checked", "violations",
                          "max_vdot", "min_v", "rho", "roa_area", "roa_fraction", "train_seconds",
                          "verify_seconds", "seed", "settings", "lyap_version", "statement"})
    EXPECT_TRUE(cert.contains(key)) << key;
  EXPECT_EQ(cert["verified"], true);
  EXPECT_EQ(cert["verifier"], "grid");
  EXPECT_EQ(cert["seed"], 12);
  EXPECT_EQ(cert["violations"], 0);
  EXPECT_GT(cert["rho"].get<double>(), 0.0);
  EXPECT_NE(cert["statement"].get<std::string>().find("not a proof between grid points"),
            std::string::npos);
  EXPECT_TRUE(fs::exists(Path("run/history.csv")));
  // The sound proof of the certified level: the certificate's level is the proven one, at
  // most the grid's own (recorded beside it).
  const auto quick = nlohmann::json::parse(Read(Path("run/sound_certificate.json")));
  EXPECT_EQ(quick["verifier"], "sound");
  EXPECT_EQ(quick["verdict"], "asymptotic stability");
  EXPECT_EQ(quick["rho"].get<double>(), cert["rho"].get<double>());
  ASSERT_TRUE(cert.contains("level")) << cert.dump(2);
  EXPECT_EQ(cert["level"]["proven_rho"], cert["rho"]);
  EXPECT_LE(cert["rho"].get<double>(), cert["level"]["grid_rho"].get<double>());
  EXPECT_NE(r.output.find("sound verifier: "), std::string::npos) << r.output;
  const std::string model = Read(Path("run/model.json"));

  // Re-verify the saved model, at the training's dense spacing and finer.
  const Result v =
      RunLyap("verify " + Path("run/model.json") + " --spacing 0.02 --out " + Path("cert.json"));
  EXPECT_EQ(v.code, 0) << v.output;
  const auto again = nlohmann::json::parse(Read(Path("cert.json")));
  EXPECT_EQ(again["rho"], cert["level"]["grid_rho"]);  // the grid's own level, not capped
  EXPECT_EQ(again["points_checked"], cert["points_checked"]);
  // A grid so coarse that only its corners are checked certifies nothing and says so.
  const Result corners =
      RunLyap("verify " + Path("run/model.json") + " --spacing 100 --random-points 0");
  EXPECT_EQ(corners.code, 3) << corners.output;
  EXPECT_EQ(corners.output.find("success criterion is met"), std::string::npos) << corners.output;

  // The sound verifier on the trained model: a complete certificate, its box list replayed,
  // and a tampered or foreign list refused.
  const Result sound = RunLyap("verify " + Path("run/model.json") + " --verifier sound --out " +
                               Path("sound.json") + " --boxes " + Path("proof.boxes"));
  EXPECT_EQ(sound.code, 0) << sound.output;
  const auto sj = nlohmann::json::parse(Read(Path("sound.json")));
  EXPECT_EQ(sj["verifier"], "sound");
  EXPECT_EQ(sj["verdict"], "asymptotic stability");
  EXPECT_EQ(sj["local"]["proven"], true);
  EXPECT_GT(sj["decrease"]["delta"].get<double>(), 0.0);
  EXPECT_EQ(sj["decrease"]["failed_boxes"], 0);
  EXPECT_GT(sj["boundary"]["v_lower_bound"].get<double>(), sj["rho"].get<double>());
  for (const char* key : {"model_hash", "arithmetic", "statement", "rho"})
    EXPECT_TRUE(sj.contains(key)) << key;
  EXPECT_EQ(RunLyap("verify " + Path("run/model.json") + " --replay " + Path("proof.boxes")).code,
            0);
  // The second-order forms: the same verdict with no more boxes, recorded in the certificate
  // and the box list, whose replay uses them; refused by the other verifiers.
  const Result second =
      RunLyap("verify " + Path("run/model.json") + " --verifier sound --second-order --out " +
              Path("sound2.json") + " --boxes " + Path("proof2.boxes"));
  EXPECT_EQ(second.code, 0) << second.output;
  const auto sj2 = nlohmann::json::parse(Read(Path("sound2.json")));
  EXPECT_EQ(sj2["verdict"], "asymptotic stability");
  EXPECT_EQ(sj2["decrease"]["second_order_form"], true);
  EXPECT_EQ(sj["decrease"]["second_order_form"], false);
  EXPECT_LE(sj2["decrease"]["boxes_evaluated"].get<int64_t>(),
            sj["decrease"]["boxes_evaluated"].get<int64_t>());
  EXPECT_NE(Read(Path("proof2.boxes")).find("\nsecond_order 1\n"), std::string::npos);
  EXPECT_NE(Read(Path("proof.boxes")).find("\nsecond_order 0\n"), std::string::npos);
  EXPECT_EQ(RunLyap("verify " + Path("run/model.json") + " --replay " + Path("proof2.boxes")).code,
            0);
  ExpectError(RunLyap("verify " + Path("run/model.json") + " --second-order"), "--second-order");
  // The proof's wall-clock limit: unproven, and the statement says why.
  const Result hurried =
      RunLyap("verify " + Path("run/model.json") + " --verifier sound --max-seconds 1e-9");
  EXPECT_EQ(hurried.code, 3) << hurried.output;
  EXPECT_NE(hurried.output.find("time limit"), std::string::npos) << hurried.output;
  std::string boxes = Read(Path("proof.boxes"));
  const size_t outside = boxes.find(" O ", boxes.find("\nleaves "));
  ASSERT_NE(outside, std::string::npos);
  boxes[outside + 1] = 'P';  // claim V' < 0 on a box outside the level set
  WriteFile("forged.boxes", boxes);
  const Result forged =
      RunLyap("verify " + Path("run/model.json") + " --replay " + Path("forged.boxes"));
  EXPECT_EQ(forged.code, 3) << forged.output;
  EXPECT_NE(forged.output.find("INVALID"), std::string::npos) << forged.output;
  // A list that leaves all of Omega to the "cube": its one box is in the cube, so the boxes
  // replay, but no local certificate covers the cube: not asymptotic stability.
  const std::string header = boxes.substr(0, boxes.find("ball_radius"));
  WriteFile("cube.boxes", header +
                              "ball_radius 1000\ninitial_cells 1\nmean_value 1\nmin_half_width "
                              "1e-7\nleaves 1\n0 - B 0\n");
  const Result cube =
      RunLyap("verify " + Path("run/model.json") + " --replay " + Path("cube.boxes"));
  EXPECT_EQ(cube.code, 3) << cube.output;
  EXPECT_NE(cube.output.find("verdict: ultimate bound"), std::string::npos) << cube.output;
  WriteFile("short.boxes", boxes.substr(0, boxes.size() / 2));
  ExpectError(RunLyap("verify " + Path("run/model.json") + " --replay " + Path("run")),
              "directory");
  ExpectError(RunLyap("verify " + Path("run/model.json") + " --replay " + Path("short.boxes")),
              "short.boxes:");
  WriteFile("lqr.json",
            R"({"system": {"name": "pendulum", "domain": {"lo": [-0.5, -0.5], "hi": [0.5, 0.5]}},
    "clf": {"kind": "quadratic", "P": [[63.62, 19.671], [19.671, 6.2523]]},
    "controller": {"kind": "lqr", "K": [[-19.671, -6.2523]]}})");
  ExpectError(RunLyap("verify " + Path("lqr.json") + " --replay " + Path("proof.boxes")),
              "another model");
  // A header promising more leaves than the file can hold is refused before allocating them.
  WriteFile("huge.boxes", header +
                              "ball_radius 1e-4\ninitial_cells 1\nmean_value 1\nmin_half_width "
                              "1e-7\nleaves 100000000\n0 - B 0\n");
  ExpectError(RunLyap("verify " + Path("run/model.json") + " --replay " + Path("huge.boxes")),
              "more than a file of");
  // A count that does not fit an int is refused before it is converted (found by
  // tests/fuzz/fuzz_box_list: the conversion was undefined behaviour).
  WriteFile("cells.boxes",
            header +
                "ball_radius 1e-4\ninitial_cells 1e300\nmean_value 1\nmin_half_width "
                "1e-7\nleaves 1\n0 - B 0\n");
  ExpectError(RunLyap("verify " + Path("run/model.json") + " --replay " + Path("cells.boxes")),
              "bad initial_cells");
  // A certificate is bound to its model: other weights beside it (or named) are refused,
  // with both hashes.
  fs::create_directories(Path("edited"));
  nlohmann::json edited = nlohmann::json::parse(model);
  auto& bias = edited["clf"]["layers"][0]["bias"][0];
  bias = bias.get<double>() + 1e-3;
  WriteFile("edited/model.json", edited.dump());
  fs::copy_file(Path("run/certificate.json"), Path("edited/certificate.json"));
  const std::string sim = " --n 2 --out " + Path("sim");
  for (const std::string& command :
       {"simulate " + Path("edited/model.json") + sim, "plot " + Path("edited"),
        "simulate " + Path("edited/model.json") + sim + " --certificate " +
            Path("run/certificate.json")}) {
    const Result stale = RunLyap(command);
    EXPECT_EQ(stale.code, 1) << command << "\n" << stale.output;
    EXPECT_NE(stale.output.find("is about another model (its model_hash is " +
                                cert["model_hash"].get<std::string>()),
              std::string::npos)
        << command << "\n"
        << stale.output;
  }
  EXPECT_FALSE(fs::exists(Path("sim")));

  // A failed run leaves the good directory as it was.
  ExpectError(RunLyap("train --system pendulum --param m=0 --out " + Path("run")), "outside");
  EXPECT_EQ(Read(Path("run/model.json")), model);
  // A directory lyap did not write is never replaced.
  fs::create_directories(Path("mine"));
  WriteFile("mine/notes.txt", "precious");
  ExpectError(RunLyap("train --system pendulum" + std::string(kCoarse) + " --out " + Path("mine")),
              "refusing");
  EXPECT_EQ(Read(Path("mine/notes.txt")), "precious");
}

TEST_F(CliTest, BadModelFiles) {
  ExpectError(RunLyap("verify " + Path("missing.json")), "missing.json");
  WriteFile("trunc.json", "{\"format\": \"lyap-model\", \"system\": {\"name\": \"pendu");
  ExpectError(RunLyap("verify " + Path("trunc.json")), "not valid JSON");
  WriteFile("nan.json",
            "{\"system\": {\"name\": \"pendulum\"}, \"clf\": {\"kind\": \"quadratic\", "
            "\"P\": [[1, NaN], [0, 1]]}, \"controller\": {\"kind\": \"lqr\", \"K\": [[-20, -6]]}}");
  ExpectError(RunLyap("verify " + Path("nan.json")), "not valid JSON");
  WriteFile(
      "null.json",
      "{\"system\": {\"name\": \"pendulum\"}, \"clf\": {\"kind\": \"quadratic\", "
      "\"P\": [[1, null], [null, 1]]}, \"controller\": {\"kind\": \"lqr\", \"K\": [[-20, -6]]}}");
  ExpectError(RunLyap("verify " + Path("null.json")), "clf.P[0][1]");
}

// A hand-written model (docs/model-format.md): the LQR CLF of the pendulum verifies; a
// broken P does not, and says so with exit code 3.
TEST_F(CliTest, HandWrittenModels) {
  // Riccati solution for m = l = 1, Q = I, R = 1 and its gain (checked in riccati_test).
  WriteFile("lqr.json",
            R"({"system": {"name": "pendulum", "domain": {"lo": [-0.5, -0.5], "hi": [0.5, 0.5]}},
    "clf": {"kind": "quadratic", "P": [[63.62, 19.671], [19.671, 6.2523]]},
    "controller": {"kind": "lqr", "K": [[-19.671, -6.2523]]}})");
  Result r = RunLyap("verify " + Path("lqr.json") + " --spacing 0.01");
  EXPECT_EQ(r.code, 0) << r.output;
  // Grid and solver side by side on the same CLF.
  r = RunLyap("verify " + Path("lqr.json") + " --spacing 0.01 --verifier both --starts 8 --out " +
              Path("both.json"));
  EXPECT_EQ(r.code, 0) << r.output;
  const auto both = nlohmann::json::parse(Read(Path("both.json")));
  EXPECT_EQ(both["ipopt"]["solves"], 16);
  EXPECT_EQ(both["ipopt"]["violation_found"], false);
  EXPECT_TRUE(both["comparison"].contains("solver_violations_missed_by_grid"));
  EXPECT_LT(both["ipopt"]["max_vdot"].get<double>(), 0.0);
  // The sound verifier with the LQR law (generic interval bound of V'): proven at rho = 0.04
  // (V on the boundary allows about 0.0425).
  r = RunLyap("verify " + Path("lqr.json") + " --verifier sound --rho 0.04 --out " +
              Path("sound.json"));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(nlohmann::json::parse(Read(Path("sound.json")))["rho"], 0.04);
  EXPECT_EQ(nlohmann::json::parse(Read(Path("sound.json")))["decrease"]["vdot_bound"],
            "interval enclosure of V'");
  EXPECT_EQ(nlohmann::json::parse(Read(Path("sound.json")))["wanted_rho"], 0.04);
  // Stopped by a box limit, --open-boxes writes where the proof is stuck: a header naming the
  // states, then boxes inside Omega with V at their centres. Another verifier refuses it.
  r = RunLyap("verify " + Path("lqr.json") + " --verifier sound --rho 0.04 --max-boxes 300 " +
              "--open-boxes " + Path("open.csv"));
  EXPECT_EQ(r.code, 3) << r.output;
  {
    std::istringstream csv(Read(Path("open.csv")));
    std::string line;
    ASSERT_TRUE(std::getline(csv, line));
    EXPECT_EQ(line, "lo_theta,lo_omega,hi_theta,hi_omega,V_centre,V_dot_centre");
    int rows = 0;
    while (std::getline(csv, line)) {
      std::vector<double> x;
      std::istringstream fields(line);
      for (std::string f; std::getline(fields, f, ',');) x.push_back(std::stod(f));
      ASSERT_EQ(x.size(), 6u) << line;
      EXPECT_TRUE(-0.5 <= x[0] && x[0] < x[2] && x[2] <= 0.5) << line;
      EXPECT_TRUE(-0.5 <= x[1] && x[1] < x[3] && x[3] <= 0.5) << line;
      EXPECT_GE(x[4], 0.0) << line;
      ++rows;
    }
    EXPECT_GT(rows, 0);
  }
  ExpectError(RunLyap("verify " + Path("lqr.json") + " --open-boxes " + Path("open2.csv")),
              "--open-boxes");
  // A level far above what V on the boundary allows is lowered, said, and fails --rho.
  r = RunLyap("verify " + Path("lqr.json") + " --verifier sound --rho 1e308 --out " +
              Path("sound_high.json"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("NOT proven at the requested level"), std::string::npos) << r.output;
  const auto high = nlohmann::json::parse(Read(Path("sound_high.json")));
  EXPECT_LT(high["rho"].get<double>(), 1e308);
  EXPECT_EQ(high["wanted_rho"], 1e308);
  WriteFile("bad.json", R"({"system": {"name": "pendulum"},
    "clf": {"kind": "quadratic", "P": [[1.0, 0.0], [0.0, 1.0]]},
    "controller": {"kind": "lqr", "K": [[0.0, 0.0]]}})");
  r = RunLyap("verify " + Path("bad.json") + " --spacing 0.05");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("NOT VERIFIED"), std::string::npos) << r.output;
  r = RunLyap("verify " + Path("bad.json") + " --verifier sound --max-boxes 200000");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("COUNTEREXAMPLE"), std::string::npos) << r.output;
}

// lyap simulate and lyap plot on a trained model, their outputs, and their bad inputs.
TEST_F(CliTest, SimulateAndPlot) {
  const Result t = RunLyap("train --system path_following --plot --trajectories 4 --resolution 41" +
                           std::string(kCoarse) + " --out " + Path("run"));
  ASSERT_EQ(t.code, 0) << t.output;
  for (const char* f :
       {"figure_v.png", "figure_vdot.png", "figure_trajectories.png", "figure_v_of_t.png"})
    EXPECT_TRUE(fs::exists(Path("run/") + f)) << f;

  Result r = RunLyap("simulate " + Path("run/model.json") + " --n 12 --out " + Path("sim"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("12 converged (100.0 %)"), std::string::npos) << r.output;
  const auto sim = nlohmann::json::parse(Read(Path("sim/simulation.json")));
  EXPECT_EQ(sim["summary"]["trajectories"], 12);
  EXPECT_EQ(sim["summary"]["started_in_roa"], 12);
  EXPECT_EQ(sim["summary"]["converged_in_roa"], 12);
  EXPECT_TRUE(sim["summary"]["contradictions"].empty());
  EXPECT_TRUE(sim["summary"]["inconclusive"].empty());
  // Too short a time limit to converge: inconclusive (exit 4), not a contradiction.
  const Result short_run = RunLyap("simulate " + Path("run/model.json") +
                                   " --n 3 --time-limit 0.01 --out " + Path("sim_short"));
  EXPECT_EQ(short_run.code, 4) << short_run.output;
  EXPECT_NE(short_run.output.find("INCONCLUSIVE: 3 trajectories"), std::string::npos)
      << short_run.output;
  EXPECT_EQ(short_run.output.find("CONTRADICTION"), std::string::npos) << short_run.output;
  const auto short_sim = nlohmann::json::parse(Read(Path("sim_short/simulation.json")));
  EXPECT_TRUE(short_sim["summary"]["contradictions"].empty());
  EXPECT_EQ(short_sim["summary"]["inconclusive"].size(), 3u);
  for (const auto& tr : sim["trajectories"]) {
    EXPECT_EQ(tr["outcome"], "converged");
    EXPECT_EQ(tr["v_decreasing"], true);
    EXPECT_LE(tr["max_abs_u"].get<double>(), 5.0);  // |u| <= 5 for path following
    EXPECT_LT(tr["final_distance"].get<double>(), 1e-3 * (1 + 1e-9));
  }
  const std::string csv = Read(Path("sim/trajectories.csv"));
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "trajectory,t,d_e,theta_e,u0,V,V_dot");

  // States from a file; the box; a directory that is not a simulation's is never replaced.
  WriteFile("starts.csv", "d_e,theta_e\n0.1, -0.1\n# a comment\n-0.2 0.05\n");
  r = RunLyap("simulate " + Path("run/model.json") + " --from " + Path("starts.csv") + " --out " +
              Path("sim"));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(nlohmann::json::parse(Read(Path("sim/simulation.json")))["summary"]["trajectories"], 2);
  EXPECT_EQ(RunLyap("simulate " + Path("run/model.json") + " --from box --n 3 --seed 4 --out " +
                    Path("box"))
                .code,
            0);
  const std::string model = Read(Path("run/model.json"));
  ExpectError(RunLyap("simulate " + Path("run/model.json") + " --n 2 --out " + Path("run")),
              "refusing");
  EXPECT_EQ(Read(Path("run/model.json")), model);
  // Figures go into a directory: a file named by --out is refused as such.
  WriteFile("a_file", "x");
  ExpectError(RunLyap("plot " + Path("run/model.json") + " --out " + Path("a_file")), "is a file");
  WriteFile("short.csv", "0.1\n");
  ExpectError(RunLyap("simulate " + Path("run/model.json") + " --from " + Path("short.csv") +
                      " --out " + Path("s2")),
              "short.csv:1: 1 numbers");
  WriteFile("outside.csv", "0.1, 5\n");
  ExpectError(RunLyap("simulate " + Path("run/model.json") + " --from " + Path("outside.csv") +
                      " --out " + Path("s2")),
              "not a finite point of the domain");
  ExpectError(RunLyap("simulate " + Path("run/model.json") + " --from " + Path("nothing.csv") +
                      " --out " + Path("s2")),
              "cannot read");
  ExpectError(RunLyap("simulate " + Path("run/model.json") + " --n 2"), "needs --out");

  // Figures elsewhere, at another size; bad figure options.
  r = RunLyap("plot " + Path("run") + " --out " + Path("figs") +
              " --size 320x240 --resolution 31 --trajectories 3");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(Path("figs/figure_v_of_t.png")));
  ExpectError(RunLyap("plot " + Path("run") + " --slice d_e,d_e"), "two different states");
  ExpectError(RunLyap("plot " + Path("run") + " --slice d_e,psi"), "--slice entry 'psi'");
  ExpectError(RunLyap("plot " + Path("run") + " --size 10"), "WxH");
}

// --method: each runs to a certificate that names the method, its controller and its ball.
TEST_F(CliTest, MethodsRecordThemselves) {
  struct Case {
    const char* system;
    const char* method;
    const char* clf;
    const char* controller;
    double radius;
  };
  for (const Case& c : {Case{"pendulum", "ours-t", "sos", "tanh_lqr", 0.0},
                        Case{"path_following", "ours-l", "sos", "lqr", 0.1},
                        Case{"pendulum", "lqr", "quadratic", "lqr", 0.0},
                        Case{"path_following", "ours", "sos", "clf_bounded", 0.0},
                        Case{"path_following", "nlc", "mlp", "lqr_unbounded", 0.1},
                        Case{"pendulum", "ulc", "mlp", "tanh_lqr", 0.2},
                        Case{"path_following", "lsnnc", "mlp", "network", 0.0},
                        Case{"pendulum", "lsnnc-ct", "mlp", "network", 0.0}}) {
    const std::string dir = Path(std::string(c.system) + "_" + c.method);
    const Result r =
        RunLyap(std::string("train --system ") + c.system + " --method " + c.method + kCoarse +
                " --set grow_epochs=5 --set baseline_max_epochs=200 --out " + dir);
    EXPECT_TRUE(r.code == 0 || r.code == 3) << c.method << "\n" << r.output;
    const auto cert = nlohmann::json::parse(Read(dir + "/certificate.json"));
    EXPECT_EQ(cert["method"], c.method);
    EXPECT_EQ(cert["clf"], c.clf);
    EXPECT_EQ(cert["controller"], c.controller);
    // Only NLC's law leaves the input bounds, and its certificate says so.
    EXPECT_EQ(cert["controller_respects_input_bounds"].get<bool>(),
              std::string(c.controller) != "lqr_unbounded");
    const bool nlc_style = std::string(c.method) == "nlc" || std::string(c.method) == "ulc";
    const bool discrete = std::string(c.method) == "lsnnc";  // its Euler-step criterion
    // NLC's disc check, LSNNC's discrete-time decrease.
    EXPECT_EQ(cert.contains("own_criterion"), nlc_style || discrete) << c.method;
    EXPECT_EQ(cert["overlooked_radius"].get<double>(), c.radius) << c.method;
    for (const char* key : {"verified_outside_ball", "rho_outside_ball", "ball_violations",
                            "holds_only_outside_ball"})
      EXPECT_TRUE(cert.contains(key)) << key;
    EXPECT_EQ(r.code == 0, cert["verified"].get<bool>()) << c.method;  // exit 0 = the whole domain
    const auto model = nlohmann::json::parse(Read(dir + "/model.json"));
    EXPECT_EQ(model["method"], c.method);
    EXPECT_EQ(model["overlooked_radius"].get<double>(), c.radius);
    EXPECT_EQ(model.contains("disc_outer_radius"), nlc_style) << c.method;
    EXPECT_EQ(model.contains("euler_step"), discrete) << c.method;
    if (nlc_style || discrete) {  // lyap verify states the method's own criterion too
      const Result v = RunLyap("verify " + dir + "/model.json --out " + dir + "/again.json");
      EXPECT_NE(v.output.find("the method's own criterion"), std::string::npos) << v.output;
      const auto again = nlohmann::json::parse(Read(dir + "/again.json"));
      if (nlc_style)
        EXPECT_EQ(again["own_criterion"]["disc_outer_radius"], model["disc_outer_radius"]);
      else
        EXPECT_EQ(again["own_criterion"]["step_dt"], model["euler_step"]["dt"]);
    }
  }
  ExpectError(RunLyap("train --system pendulum --method magic --out " + Path("x")),
              "unknown method 'magic'");
  ExpectError(RunLyap("train --system pendulum --set controller=pid --out " + Path("x")),
              "valid: clf_bounded");

  // A hand-written model checked with an overlooked ball: both verdicts are stated.
  WriteFile("lqr.json",
            R"({"system": {"name": "pendulum", "domain": {"lo": [-0.5, -0.5], "hi": [0.5, 0.5]}},
    "clf": {"kind": "quadratic", "P": [[63.62, 19.671], [19.671, 6.2523]]},
    "controller": {"kind": "lqr", "K": [[-19.671, -6.2523]]}})");
  const Result v = RunLyap("verify " + Path("lqr.json") +
                           " --spacing 0.01 --overlooked-radius 0.2 --out " + Path("c.json"));
  EXPECT_EQ(v.code, 0) << v.output;
  EXPECT_NE(v.output.find("overlooked ball"), std::string::npos) << v.output;
  const auto cert = nlohmann::json::parse(Read(Path("c.json")));
  EXPECT_EQ(cert["method"], "unknown");
  EXPECT_EQ(cert["overlooked_radius"], 0.2);
  EXPECT_EQ(cert["verified"], true);
  EXPECT_EQ(cert["verified_outside_ball"], true);
  EXPECT_EQ(cert["holds_only_outside_ball"], false);
}

// --dynamics learned end to end: trained and certified on the fitted model, the true system's
// verdict beside it; verify and simulate use the saved model or, with --dynamics true, the
// system it was learned from.
TEST_F(CliTest, LearnedDynamicsThroughTheCommandLine) {
  const std::string dir = Path("learned");
  const Result r =
      RunLyap(std::string("train --system path_following --dynamics learned") + kCoarse +
              " --set dynamics_hidden=32 --set dynamics_samples=1024 --set dynamics_iterations=300"
              " --set dynamics_fine_iterations=100 --out " +
              dir);
  ASSERT_TRUE(r.code == 0 || r.code == 3) << r.output;
  EXPECT_NE(r.output.find("dynamics: LEARNED"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("on the true system: "), std::string::npos) << r.output;
  const auto model = nlohmann::json::parse(Read(dir + "/model.json"));
  EXPECT_TRUE(model["system"].contains("learned_dynamics"));
  const auto cert = nlohmann::json::parse(Read(dir + "/certificate.json"));
  EXPECT_EQ(cert["dynamics"]["kind"], "learned");
  EXPECT_EQ(cert["settings"]["dynamics"], "learned");
  EXPECT_TRUE(cert["dynamics"]["true_system"].contains("rho"));
  for (const char* dynamics : {"model", "true"}) {
    const Result v = RunLyap("verify " + dir + "/model.json --dynamics " + dynamics + " --out " +
                             Path(std::string("v_") + dynamics + ".json"));
    EXPECT_TRUE(v.code == 0 || v.code == 3) << dynamics << "\n" << v.output;
    const Result s = RunLyap("simulate " + dir + "/model.json --dynamics " + dynamics +
                             " --n 5 --quiet --out " + Path(std::string("sim_") + dynamics));
    EXPECT_TRUE(s.code == 0 || s.code == 3 || s.code == 4) << dynamics << "\n" << s.output;
  }
  const auto on_true = nlohmann::json::parse(Read(Path("v_true.json")));
  EXPECT_EQ(on_true["settings"]["dynamics"], "true (the system the model was learned from)");
  ExpectError(RunLyap("train --system pendulum --dynamics guessed --out " + Path("x")),
              "--dynamics");
  ExpectError(RunLyap("verify " + dir + "/model.json --dynamics learned"), "--dynamics");
}

// A trajectory that starts in the claimed region and does not converge contradicts it, loudly.
TEST_F(CliTest, SimulationContradictsAFalseRegion) {
  WriteFile("bad.json", R"({"system": {"name": "pendulum"},
    "clf": {"kind": "quadratic", "P": [[1.0, 0.0], [0.0, 1.0]]},
    "controller": {"kind": "lqr", "K": [[0.0, 0.0]]}})");
  ExpectError(RunLyap("simulate " + Path("bad.json") + " --out " + Path("sim")),
              "no certificate.json");
  const Result r =
      RunLyap("simulate " + Path("bad.json") + " --rho 0.5 --n 4 --out " + Path("sim"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("CONTRADICTION"), std::string::npos) << r.output;
  const auto sim = nlohmann::json::parse(Read(Path("sim/simulation.json")));
  EXPECT_EQ(sim["summary"]["contradictions"].size(), 4u);
  EXPECT_EQ(sim["trajectories"][0]["converged"], false);
}

// docs/adding-a-system.md: a user's system in a user's front end, trained and certified.
TEST_F(CliTest, UserSystemExtensionPoint) {
  const Result sys = RunLyap("systems", LYAP_DUFFING_BINARY);
  EXPECT_NE(sys.output.find("duffing"), std::string::npos);
  const Result r = RunLyap("train --system duffing --param delta=0.5" + std::string(kCoarse) +
                               " --out " + Path("duffing"),
                           LYAP_DUFFING_BINARY);
  EXPECT_EQ(r.code, 0) << r.output;
  const auto cert = nlohmann::json::parse(Read(Path("duffing/certificate.json")));
  EXPECT_EQ(cert["verified"], true);
  EXPECT_EQ(cert["system"]["parameters"]["delta"], 0.5);
  // The stock lyap does not know the system.
  ExpectError(RunLyap("verify " + Path("duffing/model.json")), "unknown system 'duffing'");
}

}  // namespace

namespace {

// Starts `lyap ARGS` in the background with its output in `log`, sends SIGINT after 1.5 s and
// waits up to `wait_seconds` for it to end: true if it did (a survivor is killed, so no stray
// run outlives the test).
// Starts `lyap ARGS` in the background with its output in `log`; its pid, or 0.
int StartLyap(const std::string& args, const std::string& log) {
  const std::string cmd = std::string(LYAP_BINARY) + " " + args + " > " + log + " 2>&1 & echo $!";
  FILE* pipe = popen(cmd.c_str(), "r");
  int pid = 0;
  const bool started = fscanf(pipe, "%d", &pid) == 1;
  pclose(pipe);
  return started ? pid : 0;
}

// Sends `signal` to `pid` and waits up to `wait_seconds` for it to end: true if it did (a
// survivor is killed, so no stray run outlives the test).
bool StoppedInTime(int pid, int signal, int wait_seconds) {
  ::kill(pid, signal);
  for (int i = 0; i < 10 * wait_seconds && ::kill(pid, 0) == 0; ++i) ::usleep(100 * 1000);
  const bool stopped = ::kill(pid, 0) != 0;
  if (!stopped) ::kill(pid, SIGKILL);
  return stopped;
}

bool InterruptedInTime(const std::string& args, const std::string& log, int wait_seconds) {
  const int pid = StartLyap(args, log);
  if (pid == 0) return false;
  ::usleep(1500 * 1000);
  return StoppedInTime(pid, SIGINT, wait_seconds);
}

// A second writer into a directory another run is writing is refused, naming the lock; the
// user's files in a directory lyap writes stay, whatever lyap replaces.
TEST_F(CliTest, ASecondWriterIsRefusedAndTheUsersFilesStay) {
  const int pid = StartLyap("train --system pendulum --quiet --out " + Path("race"), Path("a.log"));
  ASSERT_NE(pid, 0);
  // The first run holds the lock from its start to its commit: wait until it has taken it.
  for (int i = 0; i < 600 && !fs::exists(Path(".race.lyap-lock")); ++i) ::usleep(100 * 1000);
  ASSERT_TRUE(fs::exists(Path(".race.lyap-lock")));
  ExpectError(RunLyap("train --system pendulum --method lqr --quiet --out " + Path("race")),
              "another lyap run is writing");
  EXPECT_TRUE(StoppedInTime(pid, SIGINT, 120));
  EXPECT_FALSE(fs::exists(Path("race/model.json")));  // interrupted: nothing written

  ASSERT_EQ(TrainLqrModel(), 0);
  WriteFile(Scratch("lqr/NOTES.md"), "mine");
  fs::create_directories(Path("lqr/sim"));
  WriteFile(Scratch("lqr/sim/a.csv"), "1");
  WriteFile(Scratch("lqr/thesis.tex"), "x");
  ASSERT_EQ(TrainLqrModel(), 0);  // retrained into the same directory
  EXPECT_EQ(Read(Scratch("lqr/NOTES.md")), "mine");
  EXPECT_EQ(Read(Scratch("lqr/sim/a.csv")), "1");
  EXPECT_EQ(Read(Scratch("lqr/thesis.tex")), "x");
  EXPECT_NE(Read(Scratch("lqr/model.json")).find("\"lqr\""), std::string::npos);
  // A directory that is not a lyap output is refused whole, and left as it is.
  fs::create_directories(Path("mine"));
  WriteFile(Scratch("mine/thesis.tex"), "x");
  ExpectError(RunLyap("train --system pendulum --method lqr --quiet --out " + Path("mine")),
              "refusing to replace it");
  EXPECT_EQ(Read(Scratch("mine/thesis.tex")), "x");
}

// Ctrl-C during training and during a simulation: exit 130, and the previous results stay as
// they were.
TEST_F(CliTest, InterruptLeavesPreviousResults) {
  ASSERT_EQ(
      RunLyap("train --system path_following" + std::string(kCoarse) + " --out " + Path("run"))
          .code,
      0);
  const std::string model = Read(Path("run/model.json"));
  EXPECT_TRUE(
      InterruptedInTime("train --system pendulum --quiet --out " + Path("run"), Path("log"), 120))
      << "lyap did not stop after SIGINT";
  EXPECT_NE(Read(Path("log")).find("interrupted"), std::string::npos) << Read(Path("log"));
  EXPECT_EQ(Read(Path("run/model.json")), model);
  for (const auto& entry : fs::directory_iterator(dir_))
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();

  // Ctrl-C during a long simulation: it stops within a trajectory or so, the previous
  // simulation stays as it was, and no partial trajectories.csv is left.
  ASSERT_EQ(RunLyap("simulate " + Path("run/model.json") + " --n 8 --out " + Path("sim")).code, 0);
  const std::string simulation = Read(Path("sim/simulation.json"));
  EXPECT_TRUE(
      InterruptedInTime("simulate " + Path("run/model.json") + " --n 1000000 --out " + Path("sim"),
                        Path("simlog"), 30))
      << "lyap simulate did not stop after SIGINT";
  EXPECT_NE(Read(Path("simlog")).find("interrupted"), std::string::npos) << Read(Path("simlog"));
  EXPECT_EQ(Read(Path("sim/simulation.json")), simulation);
  for (const auto& entry : fs::recursive_directory_iterator(dir_))
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
}

}  // namespace

namespace {

// Thread counts far beyond the cores are refused up front, naming the option, never a crash
// inside the OpenMP runtime.
TEST_F(CliTest, ThreadCountsAreBounded) {
  const std::string model = Path("lqr") + "/model.json";
  ExpectError(RunLyap("train --system pendulum --set threads=100000 --out " + Path("t")),
              "threads = 100000");
  ASSERT_EQ(TrainLqrModel(), 0);
  ExpectError(RunLyap("verify " + model + " --spacing 0.05 --threads 100000"), "threads = 100000");
  ExpectError(RunLyap("verify " + model + " --verifier sound --threads 100000"),
              "threads = 100000");
  ExpectError(
      RunLyap("simulate " + model + " --from box --n 2 --threads 100000 --out " + Path("sim")),
      "threads = 100000");
  EXPECT_FALSE(fs::exists(Path("sim")));
  EXPECT_EQ(RunLyap("verify " + model + " --spacing 0.05 --random-points 0 --threads 2").code, 0);
}

// Work that would not fit the memory is refused before it starts, naming the estimate and the
// fix (LYAP_MEMORY_LIMIT stands in for a small machine); a simulation past its time limit
// keeps what it ran and says it was stopped (inconclusive, exit 4).
TEST_F(CliTest, MemoryEstimatesAndTimeLimitsComeFirst) {
  ASSERT_EQ(TrainLqrModel(), 0);
  const std::string model = Path("lqr") + "/model.json";
  const std::string small = "LYAP_MEMORY_LIMIT=2e6 ";
  ExpectError(
      lyap::testing::RunCommand(small + LYAP_BINARY " verify " + model + " --spacing 0.002"),
      "needs about");
  ExpectError(
      lyap::testing::RunCommand(small + LYAP_BINARY " verify " + model + " --spacing 0.002"),
      "more than the 2 MB of memory available; choose a larger grid spacing");
  // Training refuses before its first epoch, not after it.
  const Result train =
      lyap::testing::RunCommand(small + LYAP_BINARY " train --system pendulum --out " + Path("t"));
  ExpectError(train, "needs about");
  EXPECT_EQ(train.output.find("epoch"), std::string::npos) << train.output;
  EXPECT_FALSE(fs::exists(Path("t")));
  ExpectError(lyap::testing::RunCommand(small + LYAP_BINARY " simulate " + model +
                                        " --from box --n 1000 --output-interval 0.0001 --out " +
                                        Path("sim")),
              "give fewer starts (--n), a shorter --time-limit or a longer --output-interval");
  const Result stopped = RunLyap("simulate " + model +
                                 " --from box --n 3000 --max-seconds 0.001 "
                                 "--out " +
                                 Path("sim"));
  EXPECT_EQ(stopped.code, 4) << stopped.output;
  EXPECT_NE(stopped.output.find("STOPPED: the run's time limit of 0.001 s"), std::string::npos)
      << stopped.output;
  EXPECT_EQ(stopped.output.find("CONTRADICTION"), std::string::npos) << stopped.output;
  EXPECT_NE(Read(Scratch("sim/simulation.json")).find("\"not_simulated\""), std::string::npos);
  // An output that cannot be written is refused before the check (no grid line printed).
  fs::create_directories(Path("adir"));
  const Result dir = RunLyap("verify " + model + " --spacing 0.05 --out " + Path("adir"));
  ExpectError(dir, "it is a directory; give a file name");
  EXPECT_EQ(dir.output.find("grid"), std::string::npos) << dir.output;
  ExpectError(RunLyap("verify " + model + " --verifier sound --boxes " + Path("none/b.txt")),
              "does not exist");
}

// A full disk (a 4 kB tmpfs in a private mount namespace) cannot take the finished training:
// the run fails, says where the model was kept, and that copy is the trained model.
TEST_F(CliTest, AFullDiskKeepsTheTrainedModelElsewhere) {
  if (lyap::testing::RunCommand("unshare -rm true").code != 0)
    GTEST_SKIP() << "no mount namespace here (unshare -rm failed); the full-disk case is untested";
  fs::create_directories(Path("disk"));
  const Result r = lyap::testing::RunCommand(
      "unshare -rm sh -c 'mount -t tmpfs -o size=4k tmpfs " + Path("disk") +
      " && " LYAP_BINARY
      " train --system pendulum --method lqr --set verify_spacing=0.05 --set random_points=0 "
      "--quiet --no-sound --out " +
      Path("disk") + "/run'");
  if (r.output.find("mount:") != std::string::npos)
    GTEST_SKIP() << "tmpfs cannot be mounted here: " << r.output;
  EXPECT_EQ(r.code, 1) << r.output;
  const std::string marker = "are kept in ";
  const size_t at = r.output.find(marker);
  ASSERT_NE(at, std::string::npos) << r.output;
  const std::string kept =
      r.output.substr(at + marker.size(), r.output.find(" (copy", at) - at - marker.size());
  EXPECT_EQ(RunLyap("verify " + kept + "/model.json --spacing 0.05 --random-points 0").code, 0)
      << kept;
  EXPECT_TRUE(fs::exists(kept + "/certificate.json"));
  fs::remove_all(kept);
}

// Options the chosen verifier would ignore are refused, naming the option; so is an empty --out.
TEST_F(CliTest, OptionsAVerifierIgnoresAreRefused) {
  ASSERT_EQ(TrainLqrModel(), 0);
  const std::string model = Path("lqr") + "/model.json";
  ExpectError(RunLyap("verify " + model + " --verifier grid --rho 5"), "--rho");
  ExpectError(RunLyap("verify " + model + " --max-boxes 100"), "applies only to --verifier sound");
  ExpectError(RunLyap("verify " + model + " --verifier sound --spacing 0.1"),
              "does not apply to --verifier sound");
  ExpectError(RunLyap("verify " + model + " --verifier sound --coverage 10"),
              "does not apply to --verifier sound");
  ExpectError(RunLyap("verify " + model + " --spacing 0.05 --out ''"), "needs a file name");
  EXPECT_EQ(RunLyap("verify " + model + " --verifier sound --rho 0.01 --max-boxes 100000").code, 0);
}

}  // namespace
