#!/usr/bin/env bash
# SPH benchmark: the water dam break at >= 100 000 particles (h = 1.5 dx) for a
# fixed number of steps, with 1 and 2 threads. Prints the median over RUNS of
# the step-loop throughput and the peak memory, as parseable lines:
#   particle_steps_per_s_threads1=...  peak_rss_mb_threads1=...  bytes_per_particle_threads1=...
# and, to tell the memory that grows with the particles from the fixed part
# (the program, its shared libraries, buffers of a fixed size),
#   bytes_per_particle_marginal=...  peak RSS growth per particle between DX
#                                    and a coarser lattice (1.26 DX, ~half the particles)
# Usage: bench/run.sh [RUNS=3] [STEPS=200] [DX=0.0015]
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-3}"; STEPS="${2:-200}"; DX="${3:-0.0015}"
BIN="${DEMSPH:-build/demsph}"
[ -x "$BIN" ] || bash scripts/build.sh build
OUT="$(mktemp -d /tmp/demsph-bench-XXXXXX)"
trap 'rm -rf "$OUT"' EXIT
echo "cpu=\"$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')\" ncpu=$(nproc) dx=$DX steps=$STEPS runs=$RUNS"
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
for threads in 1 2; do
  : >"$OUT/psps"; : >"$OUT/rss"
  for r in $(seq "$RUNS"); do
    "$BIN" run cases/dambreak-water.yaml -o "$OUT/run" --threads "$threads" \
      --set fluid.dx="$DX" --set time.max_steps="$STEPS" --set time.end=10 \
      --set output.interval=10 --set output.vtk=false >/dev/null 2>"$OUT/stderr" || { cat "$OUT/stderr"; exit 1; }
    line="$(grep '^done:' "$OUT/run/run.log")"
    echo "$line" | sed 's/.*particle_steps_per_s=\([^,]*\).*/\1/' >>"$OUT/psps"
    echo "$line" | sed 's/.*peak_rss_mb=\([^,]*\).*/\1/' >>"$OUT/rss"
    n="$(grep -o 'liquid: [0-9]* particles' "$OUT/run/run.log" | grep -o '[0-9]*')"
  done
  psps="$(median <"$OUT/psps")"; rss="$(median <"$OUT/rss")"
  echo "particles=$n threads=$threads runs: $(tr '\n' ' ' <"$OUT/psps")"
  echo "particle_steps_per_s_threads$threads=$psps"
  echo "peak_rss_mb_threads$threads=$rss"
  echo "bytes_per_particle_threads$threads=$(awk -v r="$rss" -v n="$n" 'BEGIN {printf "%.0f", r*1e6/n}')"
done
# memory only: a few steps at the coarser lattice, 2 threads as above
"$BIN" run cases/dambreak-water.yaml -o "$OUT/coarse" --threads 2 \
  --set fluid.dx="$(awk -v d="$DX" 'BEGIN {print 1.26 * d}')" --set time.max_steps=20 --set time.end=10 \
  --set output.interval=10 --set output.vtk=false >/dev/null 2>"$OUT/stderr" || { cat "$OUT/stderr"; exit 1; }
rss_c="$(grep '^done:' "$OUT/coarse/run.log" | sed 's/.*peak_rss_mb=\([^,]*\).*/\1/')"
n_c="$(grep -o 'liquid: [0-9]* particles' "$OUT/coarse/run.log" | grep -o '[0-9]*')"
echo "bytes_per_particle_marginal=$(awk -v r="$rss" -v n="$n" -v rc="$rss_c" -v nc="$n_c" \
  'BEGIN {printf "%.0f", (r - rc)*1e6/(n - nc)}') (peak RSS $rss_c MB at $n_c particles)"
