#!/usr/bin/env bash
# Fuzzes the case loader and validator with libFuzzer under ASan + UBSan
# (tests/fuzz/fuzz_case.c), time-boxed, and fails on a crash, a leak, a hang
# or an absurd allocation, printing the input that reproduces it.
#
# Usage: scripts/fuzz.sh [SECONDS]        fuzz for SECONDS (default 60)
#        scripts/fuzz.sh --refresh-corpus copy the repo's cases into tests/fuzz/corpus
#
# The seeds in tests/fuzz/corpus are read only: inputs the fuzzer finds go to
# build-fuzz/corpus (kept between runs, so that longer runs build on shorter
# ones), reproducers to build-fuzz/artifacts. Needs clang (install-deps.sh).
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

dir=build-fuzz
cmake -S . -B "$dir" -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEMSPH_FUZZ=ON \
  -DDEMSPH_WERROR=ON >/dev/null
cmake --build "$dir" --target fuzz_case -j"$(nproc)" >/dev/null

work="$dir/corpus" artifacts="$dir/artifacts"
mkdir -p "$work" "$artifacts"
# the harness writes its case files under TMPDIR: keep them out of /tmp's way
scratch="$(mktemp -d "$dir/tmp.XXXXXX")"
trap 'rm -rf "$scratch"' EXIT

echo "fuzz: $seconds s over $seeds (+ $(ls "$work" | wc -l) inputs of earlier runs in $work)"
# -malloc_limit_mb: one allocation above it is reported as an absurd one;
# -timeout: seconds per input before it counts as a hang. One thread: the
# loader does not need more, and the machine is shared.
rc=0
TMPDIR="$scratch" OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE \
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$dir/tests/fuzz/fuzz_case" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=1024 \
  -timeout=10 -max_len=16384 -dict=tests/fuzz/case.dict -artifact_prefix="$artifacts/" \
  -print_final_stats=1 "$work" "$seeds" >"$dir/fuzz.log" 2>&1 </dev/null || rc=$?
tail -n 25 "$dir/fuzz.log"
if [ "$rc" -ne 0 ]; then
  repro="$(grep -o "Test unit written to [^ ]*" "$dir/fuzz.log" | tail -n 1 | sed 's/Test unit written to //')"
  echo "fuzz: FAILED (exit $rc); the whole log is $dir/fuzz.log"
  if [ -n "$repro" ]; then
    echo "fuzz: reproducer: $repro"
    echo "fuzz: replay with: $dir/tests/fuzz/fuzz_case $repro"
  fi
  exit 1
fi
echo "fuzz: no crash, leak, hang or absurd allocation in $seconds s"
