#!/usr/bin/env python3
"""Dry granular column collapse (cases/granular-column.yaml): run-out and final
height against the aspect ratio.

Runs `demsph run CASE -o OUTDIR` (once per --height, the height of the grain
region, to vary the aspect ratio; or analyses OUTDIR with --no-run), reads
diagnostics.csv and reports, with L0 the gate's distance from the back wall,
H0 the settled column's height (height_solid at t = 0) and a = H0/L0:
    run-out   dL/L0 = (front_solid(end) - L0) / L0
    height    Hinf/L0 = height_solid(end) / L0
beside the quasi-two-dimensional laboratory correlation of Lube, Huppert,
Sparks & Freundt (2005), Phys. Rev. E 72, 041301: dL/L0 = 1.2 a for a < 1.8
and 1.9 a^(2/3) for a > 2.8 (in between: either). A report, not a pass/fail
check: the deposit also depends on the grains' friction and on L0/d.
Prints one line per run:  column a=... runout=... correlation=... height=...
"""
import argparse
import csv
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def correlation(a):
    if a < 1.8:
        return 1.2 * a
    if a > 2.8:
        return 1.9 * a ** (2.0 / 3.0)
    return 0.5 * (1.2 * a + 1.9 * a ** (2.0 / 3.0))


def rows(path):
    with open(path, newline="") as fh:
        return [r for r in csv.DictReader(ln for ln in fh if not ln.startswith("#"))]


def analyse(outdir, gate_x):
    d = rows(os.path.join(outdir, "diagnostics.csv"))
    h0 = float(d[0]["height_solid"])
    a = h0 / gate_x
    runout = (float(d[-1]["front_solid"]) - gate_x) / gate_x
    height = float(d[-1]["height_solid"]) / gate_x
    return a, runout, height, float(d[-1]["max_speed_solid"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demsph", default=os.path.join(HERE, "..", "build", "demsph"))
    ap.add_argument("--case", default=os.path.join(HERE, "..", "cases", "granular-column.yaml"))
    ap.add_argument("--out", default=os.path.join(HERE, "..", "results", "granular-column"))
    ap.add_argument("--gate", type=float, default=0.05, help="gate position L0 [m] (as in the case)")
    ap.add_argument("--height", type=float, nargs="*", default=[], help="grain region heights [m]")
    ap.add_argument("--no-run", action="store_true")
    a = ap.parse_args()
    runs = [(a.out, None)] if not a.height else [(f"{a.out}-h{h:g}", h) for h in a.height]
    for outdir, h in runs:
        if not a.no_run:
            cmd = [a.demsph, "run", a.case, "-o", outdir]
            if h is not None:
                cmd += ["--set", f"grains.regions.0.shape.box.max.2={h}"]
            if subprocess.run(cmd).returncode != 0:
                print(f"granular_column: the run into {outdir} failed", file=sys.stderr)
                return 2
        try:
            ar, runout, height, vmax = analyse(outdir, a.gate)
        except (OSError, KeyError, ValueError, IndexError) as e:
            print(f"granular_column: cannot read {outdir}/diagnostics.csv: {e}", file=sys.stderr)
            return 2
        print(f"column a={ar:.2f} runout_dL_over_L0={runout:.2f} correlation={correlation(ar):.2f} "
              f"height_over_L0={height:.2f} final_max_speed={vmax:.3g} ({outdir})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
