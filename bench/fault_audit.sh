#!/usr/bin/env bash
# The fault audit: lyap driven as a hostile user would (bad numbers, huge sizes, extreme
# models, kills, races, a full disk), each case run under a 130 s wall-clock limit. One line
# per case: what it does, the exit status, the seconds, the verdict and lyap's last line.
#
#   bash bench/fault_audit.sh [LYAP_BINARY] > audit.md
#
# Verdicts: "refused" (exit 1 or 2 with a message), "ran" (exit 0, 3 or 4: a result or a
# stated verdict), "stopped" (exit 130 after a signal, with the message), "CRASH" (killed by a
# signal or an uncaught exception), "SILENT>120s" (still running at 120 s without a line of
# progress), "capped" (still running at 130 s but printing progress: a stated limit ends it),
# and for the checks of files "kept" / "LOST". docs/reliability.md has a run of it.
set -uo pipefail
LYAP=${1:-build/lyap}
LYAP=$(realpath "$LYAP")
WORK=$(mktemp -d /tmp/lyap-audit.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"

echo "| case | exit | s | verdict | last line |"
echo "|---|---|---|---|---|"

# row CASE EXIT SECONDS VERDICT LAST
row() { printf '| %s | %s | %s | %s | %s |\n' "$1" "$2" "$3" "$4" "${5//|/\\|}"; }

# audit NAME ARGS...: runs lyap ARGS (a shell string) under the limit and classifies it.
audit() {
  local name=$1
  shift
  local start end rc secs
  start=$(date +%s.%N)
  timeout -s KILL 130 bash -c "$*" >out.txt 2>err.txt
  rc=$?
  end=$(date +%s.%N)
  secs=$(printf '%.1f' "$(echo "$end - $start" | bc)")
  local last verdict
  last=$(cat out.txt err.txt | grep -v -e '^\s*$' -e '^Run with --help' | tail -n 1 | cut -c1-160)
  if [ $rc -eq 137 ]; then
    if grep -q -E 'sound verifier:|\[ *[0-9.]+s\]' err.txt; then verdict=capped; else verdict='SILENT>120s'; fi
  elif [ $rc -ge 128 ] && [ $rc -ne 130 ] || grep -q -E 'terminate called|Segmentation|Aborted' err.txt; then
    verdict=CRASH
  elif [ $rc -eq 130 ]; then
    verdict=stopped
  elif [ $rc -eq 1 ] || [ $rc -eq 2 ]; then
    verdict=refused
  else
    verdict=ran
  fi
  row "$name" "$rc" "$secs" "$verdict" "$last"
}

# Models to work on: the pendulum and path following, then mutants of the pendulum's.
"$LYAP" train --system pendulum --quiet --out ip >/dev/null 2>&1
"$LYAP" train --system path_following --quiet --out pf >/dev/null 2>&1
python3 - <<'EOF'
import copy, json, os
m = json.load(open("ip/model.json"))
def write(name, model, certificate=False):
    os.makedirs(name, exist_ok=True)
    json.dump(model, open(name + "/model.json", "w"))
def scaled(model, factor):
    out = copy.deepcopy(model)
    for layer in out["clf"]["layers"]:
        w = layer["weights"]
        layer["weights"] = [[x * factor for x in r] for r in w] if isinstance(w[0], list) else [x * factor for x in w]
    return out
a = copy.deepcopy(m); a["clf"]["k"] = 0.0; write("k0", a)
a = copy.deepcopy(m); a["clf"]["k"] = 1e300; write("kbig", a)
a = copy.deepcopy(m); a["controller"]["q2"] = [1e300]; write("q2big", a)
write("wbig", scaled(m, 1e150))
a = copy.deepcopy(m); a["system"]["domain"] = {"hi": [5e-10, 5e-10], "lo": [-5e-10, -5e-10]}; write("tiny", a)
a = copy.deepcopy(m); a["clf"]["unknown_key"] = 1; write("unknown", a)
a = copy.deepcopy(m); del a["clf"]["layers"][-1]["activation"]; write("noact", a)
text = open("ip/model.json").read().replace('"k": 6', '"k": 6, "k": 0', 1)
os.makedirs("dup", exist_ok=True); open("dup/model.json", "w").write(text)
a = copy.deepcopy(m); a["system"]["domain"]["hi"] = [3.0, 3.0]; write("shrunk", a)
EOF
cp ip/certificate.json shrunk/  # a certificate of another model
# A real box list whose header then promises 10^8 leaves in a file of a few kB.
"$LYAP" verify ip/model.json --verifier sound --quiet --boxes real_boxes.txt >/dev/null 2>&1
sed 's/^leaves .*/leaves 100000000/' real_boxes.txt | head -c 4000 >boxes.txt

echo "| **crashes and unbounded runs** | | | | |"
audit "verify --threads 100000" "$LYAP verify pf/model.json --threads 100000"
audit "train --set threads=100000" "$LYAP train --system pendulum --set threads=100000 --out t1"
audit "simulate --threads 80000" "$LYAP simulate pf/model.json --threads 80000 --out s1"
audit "sound verify of clf.k = 0" "$LYAP verify k0/model.json --verifier sound"
audit "sound verify, k = 0, --max-boxes 1000" "$LYAP verify k0/model.json --verifier sound --max-boxes 1000"
audit "sound verify, domain of width 1e-9" "$LYAP verify tiny/model.json --verifier sound"
audit "simulate k = 1e300 --rho 1" "$LYAP simulate kbig/model.json --rho 1 --out s2"
audit "simulate q2 = 1e300 --rho 1" "$LYAP simulate q2big/model.json --rho 1 --out s3"
audit "simulate weights x 1e150 --rho 1" "$LYAP simulate wbig/model.json --rho 1 --out s4"
audit "plot k = 1e300" "$LYAP plot kbig/model.json --out f1"
audit "plot weights x 1e150" "$LYAP plot wbig/model.json --out f2"
audit "simulate --n 100000 (peak RSS in kB)" "/usr/bin/time -f 'peak RSS %M kB' $LYAP simulate ip/model.json --n 100000 --max-seconds 60 --out s5"
audit "verify --spacing 0.0001" "$LYAP verify ip/model.json --spacing 0.0001"
audit "verify --spacing 0.0005 (progress)" "$LYAP verify ip/model.json --spacing 0.0005 --random-points 0"
audit "verify /dev/zero" "$LYAP verify /dev/zero"
audit "box list promising 1e8 leaves" "$LYAP verify ip/model.json --replay boxes.txt"
audit "train --set random_points=1e15" "$LYAP train --system pendulum --set random_points=1e15 --out t2"
audit "train --set max_seconds=1e-9" "$LYAP train --system pendulum --set max_seconds=1e-9 --quiet --out t3"
audit "verify, 200 MB of memory (LYAP_MEMORY_LIMIT)" "LYAP_MEMORY_LIMIT=2e8 $LYAP verify ip/model.json --spacing 0.0005"

echo "| **lost or left behind** | | | | |"
mkdir -p users && echo x >users/thesis.tex && echo '{}' >users/model.json
audit "train into a directory holding thesis.tex" "$LYAP train --system pendulum --quiet --out users"
row "thesis.tex afterwards" - - "$([ -f users/thesis.tex ] && echo kept || echo LOST)" ""
cp -r ip run && echo mine >run/NOTES.md && mkdir -p run/sim && echo 1 >run/sim/a
audit "retrain into a run directory with NOTES.md, sim/" "$LYAP train --system pendulum --quiet --seed 11 --out run"
row "NOTES.md and sim/ afterwards" - - "$([ -f run/NOTES.md ] && [ -f run/sim/a ] && echo kept || echo LOST)" ""
audit "two trains into one --out" "($LYAP train --system pendulum --quiet --out race >a.txt 2>&1 & $LYAP train --system pendulum --quiet --seed 11 --out race; wait); cat a.txt"
for t in 0.5 2 4 6; do
  rm -rf killed && cp -r ip killed
  "$LYAP" train --system pendulum --quiet --seed 12 --out killed >/dev/null 2>&1 &
  pid=$!
  sleep "$t"
  kill -KILL $pid 2>/dev/null
  wait $pid 2>/dev/null
  audit "after SIGKILL at ${t} s: retrain (recovers strays)" "$LYAP train --system pendulum --quiet --seed 13 --out killed"
  row "killed/ whole, no strays" - - "$("$LYAP" verify killed/model.json --quiet >/dev/null 2>&1; r=$?; ls -d killed.* 2>/dev/null | grep -q . && echo LOST || { [ $r -le 3 ] && echo kept || echo LOST; })" ""
done
for t in 3 5 6.5; do
  rm -rf intr && cp -r ip intr
  "$LYAP" train --system pendulum --quiet --plot --seed 12 --out intr >sigint.log 2>&1 &
  pid=$!
  sleep "$t"
  kill -INT $pid 2>/dev/null
  wait $pid
  rc=$?
  # Stopped: intr/ exactly as before; finished first: the new result, whole. No strays.
  state=LOST
  if ! ls -d intr.* >/dev/null 2>&1; then
    if [ $rc -eq 130 ] && cmp -s ip/model.json intr/model.json; then state=kept; fi
    if [ $rc -eq 0 ] && "$LYAP" verify intr/model.json --quiet >/dev/null 2>&1; then state=kept; fi
  fi
  row "SIGINT at ${t} s of train --plot" "$rc" - "$([ $rc -eq 130 ] && echo stopped || echo ran)" "$(tail -n 1 sigint.log)"
  row "intr/ as before (or the new result), no strays" - - "$state" ""
done
if unshare -rm true 2>/dev/null; then
  mkdir -p disk
  audit "train onto a full disk (4 kB tmpfs)" "unshare -rm sh -c 'mount -t tmpfs -o size=4k tmpfs $WORK/disk && $LYAP train --system pendulum --quiet --out $WORK/disk/run'"
  rm -rf /tmp/lyap-rescued-*
fi

echo "| **silently accepted** | | | | |"
audit "verify --spacing nan" "$LYAP verify ip/model.json --spacing nan"
audit "sound --rho nan" "$LYAP verify ip/model.json --verifier sound --rho nan"
audit "verify --overlooked-radius nan" "$LYAP verify ip/model.json --overlooked-radius nan"
audit "train --set seed=-1" "$LYAP train --system pendulum --set seed=-1 --out t4"
audit "train --seed 99999999999999999999" "$LYAP train --system pendulum --seed 99999999999999999999 --out t5"
audit "train --param m=0x10" "$LYAP train --system pendulum --param m=0x10 --out t6"
audit "train --param kappa=1e-400" "$LYAP train --system path_following --param kappa=1e-400 --out t7"
audit "sound --rho 1e308 (says it lowered)" "$LYAP verify ip/model.json --verifier sound --rho 1e308"
audit "verify --out ''" "$LYAP verify ip/model.json --out ''"
audit "verify --verifier grid --rho 5" "$LYAP verify ip/model.json --verifier grid --rho 5"
audit "model with an unknown key" "$LYAP verify unknown/model.json"
audit "model with a duplicate key" "$LYAP verify dup/model.json"
audit "layer without activation" "$LYAP verify noact/model.json"
audit "stale certificate (shrunk domain)" "$LYAP simulate shrunk/model.json --out s6"
audit "simulate --rtol 1" "$LYAP simulate ip/model.json --rtol 1 --out s7"
audit "simulate, 0.2 s time limit (not a contradiction)" "$LYAP simulate ip/model.json --time-limit 0.2 --out s8"

echo "| **messages** | | | | |"
mkdir -p adir
audit "verify --out naming a directory" "$LYAP verify ip/model.json --out adir"
audit "plot --out naming a file" "$LYAP plot ip/model.json --out ip/model.json"
audit "verify_spacing=100" "$LYAP train --system pendulum --set verify_spacing=100 --quiet --out t8"
audit "NaN in a model" "sed 's/\"k\": 6/\"k\": NaN/' ip/model.json >nan.json; $LYAP verify nan.json"
