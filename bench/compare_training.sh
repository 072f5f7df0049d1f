#!/usr/bin/env bash
# Training variants against each other in one run on one machine: `lyap train` with the sound
# verifier on (the returned model is the best whose level it proves) for every case, seed and
# variant, one line per run, then per case and variant the medians and their ratios to the
# first variant (the baseline).
# Usage: bench/compare_training.sh BUILD_DIR SEEDS VARIANT... -- CASE...
#   SEEDS:   comma-separated, e.g. 10,11,12,13,14
#   VARIANT: NAME=OPTIONS, OPTIONS the extra `lyap train` arguments ("" for the defaults),
#            e.g. 'float64=--set train_precision=float64'
#   CASE:    SYSTEM[:NAME=VALUE[:NAME=VALUE]], e.g. pendulum:m=1.5:l=1.2
# Prints a Markdown table; the runs go to a temporary directory.
set -euo pipefail
build=$1
seeds=$2
shift 2
variants=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do variants+=("$1"); shift; done
[ $# -gt 0 ] && shift
cases=("$@")
[ ${#variants[@]} -gt 0 ] && [ ${#cases[@]} -gt 0 ] || { sed -n 2,12p "$0"; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
rows="$work/rows.jsonl"

for spec in "${cases[@]}"; do
  IFS=: read -r system params <<<"$spec:"
  param_args=()
  for p in ${params//:/ }; do param_args+=(--param "$p"); done
  for seed in ${seeds//,/ }; do
    for variant in "${variants[@]}"; do
      name=${variant%%=*}
      read -r -a extra <<<"${variant#*=}"
      out="$work/$system-$params-$seed-$name"
      start=$(date +%s.%N)
      "$build/lyap" train --system "$system" "${param_args[@]}" --seed "$seed" --quiet \
        "${extra[@]}" --out "$out" >/dev/null 2>&1 || true
      end=$(date +%s.%N)
      python3 - "$out" "$spec" "$seed" "$name" "$start" "$end" >>"$rows" <<'PY'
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
               epoch=c["training"]["certified_epoch"], epochs=c["training"]["epochs"])
except (OSError, KeyError, ValueError) as e:
    row.update(verified=False, area=0.0, rho=0.0, proven=False, epoch=-1, epochs=-1, error=str(e))
print(json.dumps(row))
PY
    done
  done
done

python3 - "$rows" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
variants = list(dict.fromkeys(r["variant"] for r in rows))
print("| case | seed | variant | proven | ROA area | rho | certified epoch / epochs | wall s |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['case']} | {r['seed']} | {r['variant']} | {'yes' if r['proven'] and r['verified'] else '**no**'} | "
          f"{r['area']:.3f} | {r['rho']:.4g} | {r['epoch']} / {r['epochs']} | {r['wall']:.1f} |")
print()
print(f"| case | variant | proven | proven area median [min, max] | wall s median [min, max] | "
      f"area ratio to {variants[0]} | time ratio |")
print("|---|---|---|---|---|---|---|")
for case in dict.fromkeys(r["case"] for r in rows):
    base = None
    for variant in variants:
        rs = [r for r in rows if r["case"] == case and r["variant"] == variant]
        ok = [r for r in rs if r["proven"] and r["verified"]]
        areas = [r["area"] for r in ok] or [0.0]
        walls = [r["wall"] for r in rs]
        med = (statistics.median(areas), statistics.median(walls))
        base = base or med
        ratio = (f"{med[0] / base[0]:.2f} | {med[1] / base[1]:.2f}" if base[0] else "- | -")
        print(f"| {case} | {variant} | {len(ok)} / {len(rs)} | {med[0]:.3f} "
              f"[{min(areas):.3f}, {max(areas):.3f}] | {med[1]:.1f} "
              f"[{min(walls):.1f}, {max(walls):.1f}] | {ratio} |")
PY
