#!/usr/bin/env bash
# The systems beyond two states, as `lyap train` runs them with their defaults: ours and the
# LQR baseline on the same domain, one line per run with the certificate's verdict, sampled
# volume (share of Omega, 95 % interval), the refutation's outcome, the coverage (uniform starts
# in Omega that converge, inside the set / outside it) and the wall time.
# Usage: bench/higher_dimensions.sh [BUILD_DIR] [SYSTEMS...]   (default: build, hcw cartpole
# quadrotor2d). Writes runs under a temporary directory; prints a Markdown table.
set -euo pipefail
build=${1:-build}
shift || true
systems=("$@")
[ ${#systems[@]} -gt 0 ] || systems=(hcw cartpole quadrotor2d)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| system | method | verified | sound verdict (rho) | ROA % of Omega [95 %] | refuted | simulations converged | coverage % [95 %] (in set, outside) | wall s |"
echo "|---|---|---|---|---|---|---|---|---|"
for system in "${systems[@]}"; do
  for method in ours lqr; do
    out="$work/$system-$method"
    start=$(date +%s.%N)
    "$build/lyap" train --system "$system" --method "$method" --out "$out" --quiet >/dev/null 2>&1 || true
    end=$(date +%s.%N)
    python3 - "$out/certificate.json" "$system" "$method" "$start" "$end" <<'PY'
import json, os, sys
c = json.load(open(sys.argv[1]))
sound_file = os.path.join(os.path.dirname(sys.argv[1]), "sound_certificate.json")
sound = "-"
if os.path.exists(sound_file):
    sc = json.load(open(sound_file))
    sound = f"{sc['verdict']} ({sc['rho']:.6g})"
volume = 1.0
for lo, hi in zip(c["region"]["lo"], c["region"]["hi"]):
    volume *= hi - lo
lo, hi = c.get("roa_volume_ci95", [0, 0])
r = c.get("refutation", {})
sim = r.get("simulation", {})
cov = r.get("coverage", {})
coverage = "-"
if cov.get("starts", 0) > 0:
    clo, chi = cov["fraction_converged_ci95"]
    coverage = (f"{100 * cov['fraction_converged']:.3g} [{100 * clo:.3g}, {100 * chi:.3g}] "
                f"({cov['converged_in_set']} / {cov['in_set']}, "
                f"{cov['converged_outside_set']} / {cov['outside_set']})")
print(f"| {sys.argv[2]} | {sys.argv[3]} | {c['verified']} | {sound} | {100 * c['roa_fraction']:.3g} "
      f"[{100 * lo / volume:.3g}, {100 * hi / volume:.3g}] | {r.get('refuted', '-')} | "
      f"{sim.get('converged', '-')} / {sim.get('starts', '-')} | {coverage} | "
      f"{float(sys.argv[5]) - float(sys.argv[4]):.0f} |")
PY
  done
done
