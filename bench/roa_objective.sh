#!/usr/bin/env bash
# ROA growth with the soft-area objective (the default) against the shaping term with the
# settings lyap used before it (roa_objective = shaping, grow_lr 1e-3, the paper's training and
# check grids), in one run on one machine: `lyap train` with the sound verifier on (the
# returned model is the best whose level it proves), one line per run and the medians.
# Usage: bench/roa_objective.sh [BUILD_DIR] [SEEDS] [CASES...]
#   SEEDS: comma-separated (default 10,11,12,13,14)
#   CASE:  SYSTEM[:NAME=VALUE[:NAME=VALUE]] (default pendulum path_following)
# Prints a Markdown table; the runs go to a temporary directory.
set -euo pipefail
build=${1:-build}
seeds=${2:-10,11,12,13,14}
shift 2 || shift $# || true
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(pendulum path_following)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
rows="$work/rows.jsonl"

# The paper's delta_learn and the check grid lyap used with it, per system.
paper_grids() {
  case "$1" in
    pendulum) echo "--set learn_spacing=0.02 --set check_spacing=0.01" ;;
    path_following) echo "--set learn_spacing=0.005 --set check_spacing=0.002" ;;
    *) echo "" ;;
  esac
}

for spec in "${cases[@]}"; do
  IFS=: read -r system params <<<"$spec:"
  param_args=()
  for p in ${params//:/ }; do param_args+=(--param "$p"); done
  for seed in ${seeds//,/ }; do
    for variant in soft_area shaping; do
      extra=()
      [ "$variant" = shaping ] && extra=(--set roa_objective=shaping --set grow_lr=0.001 $(paper_grids "$system"))
      out="$work/$system-$params-$seed-$variant"
      start=$(date +%s.%N)
      "$build/lyap" train --system "$system" "${param_args[@]}" --seed "$seed" --quiet \
        "${extra[@]}" --out "$out" >/dev/null 2>&1 || true
      end=$(date +%s.%N)
      python3 - "$out" "$spec" "$seed" "$variant" "$start" "$end" >>"$rows" <<'PY'
import json, os, sys
out, spec, seed, variant, start, end = sys.argv[1:]
row = {"case": spec, "seed": seed, "variant": variant, "wall": float(end) - float(start)}
try:
    c = json.load(open(os.path.join(out, "certificate.json")))
    s = {}
    if os.path.exists(os.path.join(out, "sound_certificate.json")):
        s = json.load(open(os.path.join(out, "sound_certificate.json")))
    row.update(verified=c["verified"], area=c["roa_area"], rho=c["rho"],
               proven=s.get("verdict") == "asymptotic stability",
               epoch=c["training"]["certified_epoch"], unproven=c["training"].get("unproven_models", 0))
except (OSError, KeyError, ValueError) as e:
    row.update(verified=False, area=0.0, rho=0.0, proven=False, epoch=-1, unproven=0, error=str(e))
print(json.dumps(row))
PY
    done
  done
done

python3 - "$rows" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print("| case | seed | objective | proven | ROA area | rho | certified epoch | wall s |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['case']} | {r['seed']} | {r['variant']} | {'yes' if r['proven'] and r['verified'] else '**no**'} | "
          f"{r['area']:.3f} | {r['rho']:.4g} | {r['epoch']} | {r['wall']:.1f} |")
print()
print("| case | objective | proven | proven area median [min, max] | wall s median [min, max] | area ratio | time ratio |")
print("|---|---|---|---|---|---|---|")
for case in dict.fromkeys(r["case"] for r in rows):
    med = {}
    for variant in ("soft_area", "shaping"):
        rs = [r for r in rows if r["case"] == case and r["variant"] == variant]
        ok = [r for r in rs if r["proven"] and r["verified"]]
        areas = [r["area"] for r in ok] or [0.0]
        walls = [r["wall"] for r in rs]
        med[variant] = (statistics.median(areas), statistics.median(walls))
        line = (f"| {case} | {variant} | {len(ok)} / {len(rs)} | {statistics.median(areas):.3f} "
                f"[{min(areas):.3f}, {max(areas):.3f}] | {statistics.median(walls):.1f} "
                f"[{min(walls):.1f}, {max(walls):.1f}] |")
        if variant == "shaping":
            a = med["soft_area"][0] / med["shaping"][0] if med["shaping"][0] else float("nan")
            t = med["soft_area"][1] / med["shaping"][1]
            line += f" {a:.2f} | {t:.2f} |"
        else:
            line += " | |"
        print(line)
PY
