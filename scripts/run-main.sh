#!/usr/bin/env bash
# The main job: installs missing packages, builds, runs the paper's solid–liquid
# dam break (cases/dambreak-solid-liquid.yaml: glass beads settled behind a gate
# under a water column, released at t = 0) and its pure-water twin (the same
# column without beads), then plots the liquid front and the bed toe beside
# Martin & Moyce's pure-water fronts and the twin's, with three snapshots.
# Results in results/dambreak-solid-liquid/ (open fluid.pvd, solid.pvd and
# walls.vtp in ParaView; fronts.png and snapshots.png there).
# About 15 minutes on 2 cores: the twin (2 min), the beads' settling, 1 s of flow.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh build
build/demsph run cases/dambreak-solid-liquid-water.yaml -o results/dambreak-solid-liquid-water
/usr/bin/python3 validation/dambreak_solid_liquid.py --demsph build/demsph --case cases/dambreak-solid-liquid.yaml \
  --out results/dambreak-solid-liquid --water-diag results/dambreak-solid-liquid-water/diagnostics.csv --no-fail
