#!/usr/bin/env bash
# rbcflow sweep end to end (the real executable: the runs are its child processes). A sweep of
# three pressure drops, two at once, one of which blows up: the failure is reported (exit 1), the
# other runs kept, sweep.csv has one row per run; a second sweep skips the completed runs; a bad
# value is refused (exit 2) before anything is written. Usage: sweep-check.sh RBCFLOW CASE DIR
set -euo pipefail
rbcflow="$1" case="$2" out="$3"
rm -rf "$out"
set +e
"$rbcflow" sweep "$case" --param fluid.pressure_drop=1e-3,2e-3,1.0 --steps 40 --jobs 2 \
  --threads 2 --out "$out" > "$out.log" 2>&1
rc=$?
set -e
cat "$out.log"
[ "$rc" -eq 1 ] || { echo "expected exit 1 (one run failed), got $rc"; exit 1; }
[ "$(wc -l < "$out/sweep.csv")" -eq 4 ] || { echo "sweep.csv: expected 3 rows"; exit 1; }
grep -q '^fluid.pressure_drop,1e-3,fluid.pressure_drop=1e-3,completed,0,40,' "$out/sweep.csv"
grep -q '^fluid.pressure_drop,2e-3,fluid.pressure_drop=2e-3,completed,0,40,' "$out/sweep.csv"
grep -q '^fluid.pressure_drop,1.0,fluid.pressure_drop=1.0,failed,1,' "$out/sweep.csv"
grep -q 'cell0_final_gamma' "$out/sweep.csv"
# The drive doubles: so does the cell's speed (Stokes flow), to 1 %.
/usr/bin/python3 - "$out/sweep.csv" <<'PY'
import csv, sys
rows = {r["value"]: r for r in csv.DictReader(open(sys.argv[1]))}
ratio = float(rows["2e-3"]["cell0_final_ux"]) / float(rows["1e-3"]["cell0_final_ux"])
print(f"cell speed ratio for twice the drive: {ratio:.5f}")
sys.exit(0 if abs(ratio - 2) < 0.02 else 1)
PY
# Again: the completed runs are skipped, the failed one is run again.
set +e
"$rbcflow" sweep "$case" --param fluid.pressure_drop=1e-3,2e-3,1.0 --steps 40 --jobs 2 \
  --threads 2 --out "$out" > "$out.log" 2>&1
set -e
[ "$(grep -c 'completed before, skipped' "$out.log")" -eq 2 ] || { cat "$out.log"; exit 1; }
# A bad value: exit 2, one line naming it, no folder for it.
set +e
msg="$("$rbcflow" sweep "$case" --param fluid.viscosity_outer=0.1,-1 --out "$out/bad" 2>&1)"
rc=$?
set -e
echo "$msg"
[ "$rc" -eq 2 ] && [ ! -e "$out/bad" ] && echo "$msg" | grep -q "value '-1'"
