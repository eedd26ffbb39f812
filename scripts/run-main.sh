#!/usr/bin/env bash
# The main job: installs missing packages, builds, runs the water dam break
# (Martin & Moyce geometry) and compares its front with the experiment.
# Results in results/dambreak-water/ (open fluid.pvd and walls.vtp in ParaView),
# the plot in results/dambreak-water/front.png.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh build
/usr/bin/python3 validation/dambreak_water.py --demsph build/demsph --case cases/dambreak-water.yaml \
  --out results/dambreak-water --png results/dambreak-water/front.png --no-fail
