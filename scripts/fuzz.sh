#!/usr/bin/env bash
# Fuzzes the case loader and validator with libFuzzer under ASan + UBSan
# (tests/fuzz/fuzz_case.c), time-boxed, and fails on a crash, a leak, a hang
# or an absurd allocation, printing the input that reproduces it.
#
# Usage: scripts/fuzz.sh [SECONDS [stl|setup]]  fuzz the case loader (or,
#                                         with `stl`, the STL reader; with
#                                         `setup`, sim_setup and the first
#                                         steps of the small valid cases,
#                                         tests/fuzz/fuzz_setup.c) for SECONDS
#                                         (default 60)
#        scripts/fuzz.sh --refresh-corpus copy the repo's cases into tests/fuzz/corpus
#
# The seeds in tests/fuzz/corpus (corpus-stl) are read only: inputs the
# fuzzer finds go to build-fuzz/corpus (corpus-stl), kept between runs so that
# longer runs build on shorter ones; reproducers go to build-fuzz/artifacts.
# Needs clang (install-deps.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

seeds=tests/fuzz/corpus
refresh_corpus() {
  mkdir -p "$seeds"
  for f in cases/*.yaml tests/cases/*.yaml tests/data/good/*.yaml tests/data/bad/*.yaml; do
    # one flat directory: the source directory goes into the name
    cp "$f" "$seeds/$(dirname "$f" | tr / -)-$(basename "$f")"
  done
}
if [ "${1:-}" = "--refresh-corpus" ]; then
  refresh_corpus
  echo "fuzz: $(ls "$seeds" | wc -l) seeds in $seeds"
  exit 0
fi
seconds="${1:-60}"
target=fuzz_case dict=tests/fuzz/case.dict corpus=corpus
if [ "${2:-}" = "stl" ]; then
  target=fuzz_stl dict=tests/fuzz/stl.dict corpus=corpus-stl seeds=tests/fuzz/corpus-stl
elif [ "${2:-}" = "setup" ]; then
  # the case loader's dictionary; the seeds are built below from the list
  target=fuzz_setup corpus=corpus-setup seeds=build-fuzz/seeds-setup
elif [ -n "${2:-}" ] || ! [[ "$seconds" =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz.sh [SECONDS [stl|setup]] | --refresh-corpus" >&2
  exit 1
fi

dir=build-fuzz
cmake -S . -B "$dir" -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEMSPH_FUZZ=ON \
  -DDEMSPH_WERROR=ON >/dev/null
cmake --build "$dir" --target "$target" -j"$(nproc)" >/dev/null

if [ "$target" = fuzz_setup ]; then
  # each seed: the case file, then its overrides, each after a NUL (the harness's input)
  rm -rf "$seeds" && mkdir -p "$seeds"
  grep -v '^#' tests/fuzz/setup-seeds.txt | while read -r name case sets; do
    [ -n "$name" ] || continue
    { cat "$case"; for kv in $sets; do printf '\0%s' "$kv"; done; } >"$seeds/$name"
  done
fi
work="$dir/$corpus" artifacts="$dir/artifacts" log="$dir/$target.log"
mkdir -p "$work" "$artifacts"
# the harness writes its case files under TMPDIR: keep them out of /tmp's way
scratch="$(mktemp -d "$dir/tmp.XXXXXX")"
trap 'rm -rf "$scratch"' EXIT

echo "fuzz: $target, $seconds s over $seeds (+ $(ls "$work" | wc -l) inputs of earlier runs in $work)"
# -malloc_limit_mb: one allocation above it is reported as an absurd one;
# -timeout: seconds per input before it counts as a hang: the slowest
# legitimate inputs (1000 aliased shapes, the most a case may hold) take
# about 1 s under ASan, and took 13 s on a loaded machine. One thread: the
# loader does not need more, and the machine is shared.
rc=0
TMPDIR="$scratch" OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE \
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$dir/tests/fuzz/$target" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=1024 \
  -timeout=30 -max_len=16384 -dict="$dict" -artifact_prefix="$artifacts/" \
  -print_final_stats=1 "$work" "$seeds" >"$log" 2>&1 </dev/null || rc=$?
tail -n 25 "$log"
if [ "$rc" -ne 0 ]; then
  repro="$(grep -o "Test unit written to [^ ]*" "$log" | tail -n 1 | sed 's/Test unit written to //')"
  echo "fuzz: FAILED (exit $rc); the whole log is $log"
  if [ -n "$repro" ]; then
    echo "fuzz: reproducer: $repro"
    echo "fuzz: replay with: $dir/tests/fuzz/$target $repro"
  fi
  exit 1
fi
echo "fuzz: $target: no crash, leak, hang or absurd allocation in $seconds s"
