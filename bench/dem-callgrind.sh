#!/usr/bin/env bash
# Instructions per particle-step of the settled bed, demsph beside LAMMPS, counted by
# callgrind: repeatable on a shared or noisy machine, where timings drift by ±15 %
# (docs/performance.md, "Instructions against LAMMPS").
# The bench bed (cases/bench-bed.yaml, bench/peers/lammps/in.dem_settle) is poured for NPREP
# steps at full speed in each code and its state saved (demsph: the checkpoint at the end;
# LAMMPS: write_restart); each code then continues from it for N1 and for N2 steps under
# callgrind on one thread / rank. The difference of the two counts is the cost of N2 − N1
# steps without the set-up (reading the state, the first list).
# demsph is built without AVX-512 for this (valgrind 3.19 does not decode it), so its count
# is of the AVX2 code; the contact terms' share is larger than with AVX-512.
# Prints parseable lines:
#   demsph_instr_per_particle_step=...  demsph_force_loop_instr_per_particle_step=...
#   lammps_instr_per_particle_step=...  lammps_pair_instr_per_particle_step=...
# Usage: bench/dem-callgrind.sh     Env: NPREP=30000 N1=100 N2=300 (about 10 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
NPREP="${NPREP:-30000}"; N1="${N1:-100}"; N2="${N2:-300}"
for pkg in valgrind:valgrind lmp:lammps; do
  if ! command -v "${pkg%%:*}" >/dev/null 2>&1; then
    echo "# ${pkg%%:*} not found: installing Debian package ${pkg#*:}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update >/dev/null && apt-get install -y "${pkg#*:}" >/dev/null
  fi
done
OUT="$(mktemp -d /tmp/demsph-callgrind-XXXXXX)"
trap 'rm -rf "$OUT"' EXIT
NGRAIN=50430
DT=4.0e-6
t_at() { awk -v n="$1" -v dt="$DT" 'BEGIN {printf "%.10g", n*dt}'; }

cmake -S . -B "$OUT/build" -DCMAKE_BUILD_TYPE=Release -DDEMSPH_NATIVE=OFF -DCMAKE_C_FLAGS="-march=x86-64-v3" \
  >/dev/null
cmake --build "$OUT/build" -j"$(nproc)" --target demsph >/dev/null
BIN="$OUT/build/demsph"

# the poured beds
"$BIN" run cases/bench-bed.yaml -o "$OUT/prep" --threads "$(nproc)" --set time.end="$(t_at "$NPREP")" \
  --set output.interval="$(t_at "$NPREP")" >"$OUT/prep.log" 2>&1 || { cat "$OUT/prep.log"; exit 1; }
CKPT="$(ls "$OUT"/prep/checkpoint_*.ckpt | tail -n 1)"
IN=bench/peers/lammps/in.dem_settle
sed -e 's/^print "BENCH_BLOCK bed"/write_restart bed.restart/' -e '/^run  *\${nbed}/d' "$IN" >"$OUT/in.prep"
# the resumed bed: the state, then the pair style and fixes of in.dem_settle again
{
  echo 'variable nbed index 100'
  echo 'units si'
  echo 'atom_style sphere'
  echo 'read_restart bed.restart'
  grep -E '^(newton|comm_modify|variable +(d|rho|kn|kt|meff|gn|gt|mu|dt) |pair_style|pair_coeff|neighbor|neigh_modify|timestep|fix )' "$IN"
  echo 'run ${nbed}'
} >"$OUT/in.bed"
(cd "$OUT" && mpirun --allow-run-as-root --oversubscribe -np "$(nproc)" lmp -in in.prep -log log.prep -screen none \
  -var nprep "$NPREP" >/dev/null)

# callgrind's total, and the exclusive count of the functions matching $2
count() { # callgrind-out pattern -> "total function"
  callgrind_annotate --auto=no "$1" 2>/dev/null | awk -v pat="$2" '
    /PROGRAM TOTALS/ {gsub(",", "", $1); total = $1}
    $0 ~ pat {gsub(",", "", $1); fn += $1}
    END {printf "%s %s\n", total, fn + 0}'
}
for n in "$N1" "$N2"; do
  valgrind --tool=callgrind --callgrind-out-file="$OUT/cg.demsph.$n" "$BIN" run cases/bench-bed.yaml \
    -o "$OUT/dem$n" --threads 1 --restart "$CKPT" --set time.end="$(t_at $((NPREP + n)))" \
    --set output.interval="$(t_at $((NPREP + n)))" >/dev/null 2>"$OUT/vg.demsph.$n"
  (cd "$OUT" && valgrind --tool=callgrind --callgrind-out-file="cg.lammps.$n" lmp -in in.bed -log "log.bed$n" \
    -screen none -var nbed "$n" >/dev/null 2>"vg.lammps.$n")
done
per_ps() { awk -v a="$1" -v b="$2" -v m=$((N2 - N1)) -v n="$NGRAIN" 'BEGIN {printf "%.0f", (b - a) / m / n}'; }
read -r dt1 df1 <<<"$(count "$OUT/cg.demsph.$N1" 'forces_(linear|hertz)|dem_iact')"
read -r dt2 df2 <<<"$(count "$OUT/cg.demsph.$N2" 'forces_(linear|hertz)|dem_iact')"
read -r lt1 lf1 <<<"$(count "$OUT/cg.lammps.$N1" 'PairGranHookeHistory::compute')"
read -r lt2 lf2 <<<"$(count "$OUT/cg.lammps.$N2" 'PairGranHookeHistory::compute')"
echo "grains=$NGRAIN nprep=$NPREP steps=$((N2 - N1))"
echo "demsph_instr_per_particle_step=$(per_ps "$dt1" "$dt2") demsph_force_loop_instr_per_particle_step=$(per_ps "$df1" "$df2")"
echo "lammps_instr_per_particle_step=$(per_ps "$lt1" "$lt2") lammps_pair_instr_per_particle_step=$(per_ps "$lf1" "$lf2")"
