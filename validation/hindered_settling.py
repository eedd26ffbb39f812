#!/usr/bin/env python3
"""Hindered settling: the mean settling speed of a uniform suspension against
its solid fraction, U/u_t = eps^n (Richardson & Zaki 1954).

Runs `demsph run cases/hindered-settling.yaml` once per solid fraction (--phi)
with `--set grains.regions.0.solid_fraction=PHI`, reads the grains' frames
(solid.pvd), and takes U = minus the mean vertical velocity of the grains in
the middle of the column (away from the bottom where a bed forms and the top
where a clear layer opens) over the window --window. u_t is the single
bead's terminal speed of the drag law at eps = 1. Prints one line per
solid fraction and the fitted exponent

    hindered_settling_exponent=... (fit of log(U/u_t) against log(eps), N points)

beside the exponent the drag law itself implies for this suspension (the
force balance of a bead, eps (rho_s - rho) V g = K(eps, slip) slip with
slip = U/eps for zero net volume flux) and Richardson & Zaki's n(Re_t)
(4.65 below Re_t = 0.2, 4.4 Re_t^-0.03 up to 1, 4.4 Re_t^-0.1 up to 500,
2.4 above). Writes a plot (--png). Informational: exit 0 once the analysis
ran, 2 if a run or a file failed.

J. F. Richardson and W. N. Zaki (1954), Sedimentation and fluidisation:
Part I, Trans. Instn Chem. Engrs 32, 35-53.
"""
import argparse
import math
import os
import re
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import vtp  # noqa: E402

NAME = "hindered_settling"


def fail(msg):
    print(f"{NAME}: {msg}", file=sys.stderr)
    sys.exit(2)


def case_value(used_case, key, section):
    """A number of used_case.yaml under `section:` (first match), or None."""
    text = open(used_case).read()
    m = re.search(rf"^{section}:\n((?:[ -].*\n)+)", text, re.M)
    if not m:
        return None
    v = re.search(rf"^\s*-?\s*{key}:\s*([-+0-9.eE]+)", m.group(1), re.M)
    return float(v.group(1)) if v else None


def wen_yu_k(d, rho, mu, eps, slip):
    """Gidaspow's drag for eps > 0.8 (Wen-Yu), K = 3 pi mu d (1 + 0.15 Re^0.687) eps^-2.65."""
    re_ = eps * rho * slip * d / mu
    if re_ < 1000:
        return 3 * math.pi * mu * d * (1 + 0.15 * re_ ** 0.687) * eps ** -2.65
    return 0.44 * math.pi / 8 * rho * d * d * slip * eps * eps ** -2.65


def ergun_k(d, rho, mu, eps, slip):
    vol = math.pi / 6 * d ** 3
    return (150 * (1 - eps) * mu / (eps * d * d) + 1.75 * rho * slip / d) * vol


def law_k(d, rho, mu, eps, slip):
    return wen_yu_k(d, rho, mu, eps, slip) if eps > 0.8 else ergun_k(d, rho, mu, eps, slip)


def implied_speed(d, rho_s, rho, mu, eps):
    """Settling speed U of a suspension by the law: eps (rho_s - rho) V g = K (U/eps)."""
    vol, g = math.pi / 6 * d ** 3, 9.81
    weight = eps * (rho_s - rho) * vol * g
    lo, hi = 0.0, 10.0
    for _ in range(200):
        u = 0.5 * (lo + hi)
        slip = u / eps
        if law_k(d, rho, mu, eps, slip) * slip > weight:
            hi = u
        else:
            lo = u
    return 0.5 * (lo + hi)


def rz_exponent(re_t):
    if re_t < 0.2:
        return 4.65
    if re_t < 1:
        return 4.4 * re_t ** -0.03
    if re_t < 500:
        return 4.4 * re_t ** -0.1
    return 2.4


def fit_exponent(eps, ratio):
    x, y = np.log(eps), np.log(ratio)
    return float(np.sum(x * y) / np.sum(x * x))  # through the origin: U = u_t at eps = 1


def measure(outdir, window, zband):
    pvd = os.path.join(outdir, "solid.pvd")
    if not os.path.isfile(pvd):
        fail(f"{pvd}: missing (was output.vtk off?)")
    speeds = []
    for t, f in vtp.frames(pvd):
        if not (window[0] <= t <= window[1]):
            continue
        d = vtp.read_points(os.path.join(outdir, f))
        z, vz = d["Points"][:, 2], d["velocity"][:, 2]
        sel = (z > zband[0]) & (z < zband[1])
        if sel.any():
            speeds.append(-float(np.mean(vz[sel])))
    if not speeds:
        fail(f"{outdir}: no frame in the window {window}")
    return float(np.mean(speeds)), len(speeds)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--demsph", default=os.path.join(HERE, "..", "build", "demsph"))
    p.add_argument("--case", default=os.path.join(HERE, "..", "cases", "hindered-settling.yaml"))
    p.add_argument("--out", default="results/hindered-settling")
    p.add_argument("--phi", type=float, nargs="+", default=[0.05, 0.1, 0.2])
    p.add_argument("--window", type=float, nargs=2, default=[0.02, 0.04], help="averaging window [s]")
    p.add_argument("--zband", type=float, nargs=2, default=[0.015, 0.045], help="grains counted [m]")
    p.add_argument("--no-run", action="store_true")
    p.add_argument("--png", default=None)
    args = p.parse_args()

    rows = []
    for phi in args.phi:
        out = f"{args.out}-phi{phi:g}"
        if not args.no_run:
            cmd = [args.demsph, "run", args.case, "-o", out, "--set", f"grains.regions.0.solid_fraction={phi}",
                   "--set", "output.vtk=true", "--set", "output.interval=0.004"]
            print("+", " ".join(cmd), flush=True)
            if subprocess.run(cmd).returncode != 0:
                fail(f"demsph failed for phi = {phi}")
        used = os.path.join(out, "used_case.yaml")
        rho, mu = case_value(used, "density", "fluid"), case_value(used, "viscosity", "fluid")
        d = case_value(used, "diameter", "grains")
        rho_s = float(re.search(r"materials:\n\s*- name: \S+\n\s*density: ([-+0-9.eE]+)", open(used).read()).group(1))
        u, n_frames = measure(out, args.window, args.zband)
        rows.append((phi, u, n_frames, d, rho_s, rho, mu))

    d, rho_s, rho, mu = rows[0][3:]
    u_t = implied_speed(d, rho_s, rho, mu, 1.0)
    re_t = rho * u_t * d / mu
    eps = np.array([1 - r[0] for r in rows])
    ratio = np.array([r[1] / u_t for r in rows])
    implied = np.array([implied_speed(d, rho_s, rho, mu, e) / u_t for e in eps])
    for (phi, u, n_frames, *_), r, ri in zip(rows, ratio, implied):
        print(f"phi={phi:g} eps={1 - phi:.3f} U={u:.5g} m/s U/u_t={r:.4f} (law implies {ri:.4f}; "
              f"{n_frames} frames)")
    n_sim, n_law, n_rz = fit_exponent(eps, ratio), fit_exponent(eps, implied), rz_exponent(re_t)
    print(f"single bead: u_t = {u_t:.5g} m/s, Re_t = {re_t:.3g}")
    print(f"hindered_settling_exponent={n_sim:.3f} (fit of log(U/u_t) against log(eps), {len(rows)} points); "
          f"the drag law implies {n_law:.3f}; Richardson-Zaki n(Re_t) = {n_rz:.3f}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        e = np.linspace(min(eps) - 0.05, 1.0, 50)
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.plot(eps, ratio, "o", label=f"demsph (n = {n_sim:.2f})")
        ax.plot(e, e ** n_law, "-", label=f"drag law implies (n = {n_law:.2f})")
        ax.plot(e, e ** n_rz, "--", label=f"Richardson & Zaki (n = {n_rz:.2f})")
        ax.set_xlabel("voidage ε")
        ax.set_ylabel("U / u_t")
        ax.legend()
        ax.grid(alpha=0.3)
        png = args.png or f"{args.out}.png"
        fig.tight_layout()
        fig.savefig(png, dpi=120)
        print(f"plot: {png}")
    except ImportError:
        print(f"{NAME}: matplotlib not available, no plot", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
