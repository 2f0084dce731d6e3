#!/usr/bin/env bash
# Single precision (a build with -DRBCFLOW_SINGLE=ON) against double: the small constricted pipe
# with a cell (tests/mpi/split-cell.toml, 300 steps), every column of timeseries.csv (Gamma, the
# cell's velocity, the flow rate, ...) within 0.5 % relative. Usage: compare-single.sh DOUBLE SINGLE
set -euo pipefail
double_exe="$1" single_exe="$2"
here="$(cd "$(dirname "$0")" && pwd)"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for kind in double single; do
  exe="${kind}_exe"
  OMP_NUM_THREADS=1 "${!exe}" run "$here/../mpi/split-cell.toml" --steps 300 --quiet --threads 1 \
    --out "$out/$kind"
  # The build is what it says (else the comparison below would be of double with itself).
  grep -q "\"precision\": \"$kind\"" "$out/$kind/summary.json" ||
    { echo "compare-single: ${!exe} is not a $kind-precision build"; exit 1; }
done
/usr/bin/python3 "$here/../mpi/compare_series.py" "$out/double/timeseries.csv" \
  "$out/single/timeseries.csv" --rtol 5e-3 --min-rows 16
