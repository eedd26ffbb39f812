#!/usr/bin/env bash
# Coupled benchmark: the main job (cases/dambreak-solid-liquid.yaml: 16 000
# liquid particles, 7 000 beads) for a fixed number of liquid steps after its
# settling stage, and its pure-water twin (the same column without beads) for
# as many steps, with 1 and 2 threads. Prints the medians over RUNS of the
# step loop's particle-steps/s (liquid + grains; the settling stage is not in
# it) and their ratio, as parseable lines:
#   coupled_particle_steps_per_s_threads1=...  water_particle_steps_per_s_threads1=...  ratio_threads1=...
# Issue 4's target: ratio >= 2/3 (the coupling must not dominate the cost).
# Usage: bench/coupled.sh [RUNS=3] [STEPS=300]
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-3}"; STEPS="${2:-300}"
BIN="${DEMSPH:-build/demsph}"
[ -x "$BIN" ] || bash scripts/build.sh build
OUT="$(mktemp -d /tmp/demsph-bench-XXXXXX)"
trap 'rm -rf "$OUT"' EXIT
echo "cpu=\"$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')\" ncpu=$(nproc) steps=$STEPS runs=$RUNS"
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
rate() { # case threads -> particle-steps/s of the step loop
  "$BIN" run "$1" -o "$OUT/run" --threads "$2" --set time.max_steps="$STEPS" --set time.end=10 \
    --set output.interval=10 --set output.vtk=false >/dev/null 2>"$OUT/stderr" || { cat "$OUT/stderr"; exit 1; }
  grep '^done:' "$OUT/run/run.log" | sed 's/.*particle_steps_per_s=\([^,]*\).*/\1/'
}
for threads in 1 2; do
  : >"$OUT/c"; : >"$OUT/w"
  for r in $(seq "$RUNS"); do
    rate cases/dambreak-solid-liquid.yaml "$threads" >>"$OUT/c"
    rate cases/dambreak-solid-liquid-water.yaml "$threads" >>"$OUT/w"
  done
  c="$(median <"$OUT/c")"; w="$(median <"$OUT/w")"
  echo "threads=$threads coupled runs: $(tr '\n' ' ' <"$OUT/c") water runs: $(tr '\n' ' ' <"$OUT/w")"
  echo "coupled_particle_steps_per_s_threads$threads=$c"
  echo "water_particle_steps_per_s_threads$threads=$w"
  echo "ratio_threads$threads=$(awk -v c="$c" -v w="$w" 'BEGIN {printf "%.3f", c/w}')"
done
