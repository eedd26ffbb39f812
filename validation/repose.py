#!/usr/bin/env python3
"""Angle of repose of a poured heap (cases/repose.yaml).

Runs `demsph run cases/repose.yaml -o OUTDIR` unless --no-run, reads the last
frame of OUTDIR/solid.pvd, and fits the heap's flanks: the grains are binned
by their distance r from the heap's axis (bins one diameter wide), the surface height in each bin is
the highest grain top, and a straight line is fitted to the surface between
20 % and 80 % of the heap's height (the rounded top and the spread-out toe
are not the flank). The angle is atan(-slope).

Prints:  repose_angle_deg=XX.X (N bins, G grains)   and writes OUTDIR/repose.png.
With --seeds S1 S2 ...: one heap per seed of the grains' lattice jitter
(grains.regions.0.seed), in OUTDIR/seed_S, each printed, then
repose_angle_deg=XX.X as their mean, with the spread. One heap of 1 800 beads
is one sample of a chaotic pour: the same case gave 19.5-22.7 degrees over
four seeds with demsph 0.14 and 19.3-23.4 with 0.15, whose grains' forces
differ only in the order of their sums (round-off), so the check is on the
mean of several heaps.
Exit 0 if the angle (or the mean) lies in [--min, --max] degrees (default
20..30: glass beads, Zhou, Xu, Yu & Zulli 2002, Powder Technol. 125, 45-54),
1 if not, 2 if a run or its files could not be used.
"""
import argparse
import math
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import vtp  # noqa: E402


def heap_angle(points, diam, axis_xy, d_bin):
    """(angle in degrees, r of bin centres, surface heights, fitted mask)."""
    r = np.hypot(points[:, 0] - axis_xy[0], points[:, 1] - axis_xy[1])
    top = points[:, 2] + 0.5 * diam
    edges = np.arange(0.0, r.max() + d_bin, d_bin)
    idx = np.digitize(r, edges) - 1
    rc, zs = [], []
    for b in range(len(edges) - 1):
        sel = idx == b
        if np.count_nonzero(sel) >= 3:  # a bin with a stray grain or two is not the surface
            rc.append(0.5 * (edges[b] + edges[b + 1]))
            zs.append(top[sel].max())
    rc, zs = np.array(rc), np.array(zs)
    hmax = zs.max()
    fit = (zs > 0.2 * hmax) & (zs < 0.8 * hmax)
    if np.count_nonzero(fit) < 3:
        return math.nan, rc, zs, fit
    slope = np.polyfit(rc[fit], zs[fit], 1)[0]
    return math.degrees(math.atan(-slope)), rc, zs, fit


def one_heap(a, out, extra):
    """The angle of the heap in out (run first unless --no-run), or None."""
    if not a.no_run:
        cmd = [a.demsph, "run", a.case, "-o", out]
        for s in a.set + extra:
            cmd += ["--set", s]
        if subprocess.run(cmd).returncode != 0:
            print("repose: the run failed", file=sys.stderr)
            return None
    try:
        last = vtp.frames(os.path.join(out, "solid.pvd"))[-1][1]
        f = vtp.read_points(os.path.join(out, last))
    except (OSError, IndexError, ValueError) as e:
        print(f"repose: cannot read the grains of {out}: {e}", file=sys.stderr)
        return None
    pts, diam = f["Points"], f["diameter"]
    angle, rc, zs, fit = heap_angle(pts, diam, (0.0, 0.0), diam.max())
    print(f"repose_angle_deg={angle:.1f} ({np.count_nonzero(fit)} bins, {len(diam)} grains)")
    plot_heap(out, pts, rc, zs, fit, angle)
    return angle


def plot_heap(out, pts, rc, zs, fit, angle):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    r_all = np.hypot(pts[:, 0], pts[:, 1])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(r_all * 1e3, (pts[:, 2]) * 1e3, ".", ms=1, color="0.7", label="grains")
    ax.plot(rc * 1e3, zs * 1e3, "k-", label="surface")
    ax.plot(rc[fit] * 1e3, zs[fit] * 1e3, "ro", ms=3, label=f"fitted flank: {angle:.1f}°")
    ax.set_xlabel("distance from the axis [mm]")
    ax.set_ylabel("height [mm]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "repose.png"), dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demsph", default=os.path.join(HERE, "..", "build", "demsph"))
    ap.add_argument("--case", default=os.path.join(HERE, "..", "cases", "repose.yaml"))
    ap.add_argument("--out", default=os.path.join(HERE, "..", "results", "repose"))
    ap.add_argument("--no-run", action="store_true", help="analyse an existing OUTDIR")
    ap.add_argument("--set", action="append", default=[], help="passed to demsph as --set")
    ap.add_argument("--seeds", type=int, nargs="+", help="one heap per seed; the check is on their mean")
    ap.add_argument("--min", type=float, default=20.0)
    ap.add_argument("--max", type=float, default=30.0)
    a = ap.parse_args()
    if not a.seeds:
        angle = one_heap(a, a.out, [])
        if angle is None:
            return 2
        return 0 if a.min <= angle <= a.max else 1
    angles = []
    for seed in a.seeds:
        print(f"repose: heap with seed {seed}")
        angle = one_heap(a, os.path.join(a.out, f"seed_{seed}"), [f"grains.regions.0.seed={seed}"])
        if angle is None:
            return 2
        angles.append(angle)
    mean = float(np.mean(angles))
    spread = float(np.std(angles, ddof=1)) if len(angles) > 1 else 0.0
    print(f"repose_angle_deg={mean:.1f} (mean of {len(angles)} heaps: "
          f"{', '.join(f'{x:.1f}' for x in angles)}; standard deviation {spread:.1f})")
    return 0 if a.min <= mean <= a.max else 1


if __name__ == "__main__":
    sys.exit(main())
