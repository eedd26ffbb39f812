#!/usr/bin/env bash
# Configures and builds demsph into build/ (Release, -Werror).
# Usage: scripts/build.sh [BUILD_DIR] [extra cmake args...]
set -euo pipefail
cd "$(dirname "$0")/.."
dir="${1:-build}"
shift || true
cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release -DDEMSPH_WERROR=ON "$@" >/dev/null
# (a later -DCMAKE_BUILD_TYPE in "$@" overrides the Release default)
cmake --build "$dir" -j"$(nproc)"
