#!/usr/bin/env python3
"""Solid-liquid dam break: liquid front and bed toe beside Martin & Moyce (1952).

Runs `demsph run CASE -o OUTDIR [--set KEY=VALUE]...` (skipped with --no-run),
reads OUTDIR/diagnostics.csv and non-dimensionalises, as for the water dam
break (validation/dambreak_water.py), the liquid front `front_fluid` and the
bed toe `front_solid` (distances from the left wall x = 0) as Z = front / a
and the time as T = t * sqrt(2 g / a), a the column's width (--a, 0.05 m),
|g| from the `gravity: [...]` line of OUTDIR/used_case.yaml (else 9.81).

Writes
    OUTDIR/fronts.png     Z(T) of the liquid front and of the bed toe beside
                          the pure-water experiment (n^2 = 2) and, with
                          --water-diag, a pure-water run's front (dashed);
    OUTDIR/snapshots.png  one figure, one panel per --snapshots time (default
                          0.1 0.2 0.4 s): side view (x-z) of the liquid
                          particles and of the grains (marker size = diameter)
                          of the output frame nearest that time.
A run with liquid only or grains only (no solid.pvd / fluid.pvd, no
front_solid column or an all-nan one) is plotted with what there is.

Prints parseable lines:
    solid_liquid_front: T=1.0 Z_fluid=... Z_solid=... [Z_water=...]   (a few T)
    front_fluid_vs_martin_moyce_max_rel_diff=...   (T in [0.5, 3]; informational:
        the bed slows the liquid, so no agreement is expected)
    liquid_front_ahead_of_bed_toe=yes|no|n/a   (yes: front_fluid >= front_solid
        at every output with t > 0.05 s where both are defined; n/a: the run
        has one phase only, or no such output)

Exit status: 0 the analysis ran and the verdict is yes or n/a; 1 it is no
(--no-fail: 0); 2 the run failed or a file could not be read.

Reference: J. C. Martin and W. J. Moyce (1952), An experimental study of the
collapse of liquid columns on a rigid horizontal plane, Phil. Trans. R. Soc.
Lond. A 244, 312-324. See validation/README.md.
"""
import argparse
import csv
import html
import math
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import vtp  # noqa: E402
from dambreak_water import dx_of, gravity_of  # noqa: E402  (the same used_case.yaml parsing)

DEFAULT_EXP = os.path.join(HERE, "data", "martin-moyce-1952.csv")
T_MIN, T_MAX = 0.5, 3.0                      # the window compared with the experiment
T_REPORT = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)    # where solid_liquid_front lines are printed
NAME = "dambreak_solid_liquid"


class InputError(Exception):
    """A file that is there to be read but cannot be used (exit 2)."""


# ---------------------------------------------------------------- inputs


def read_table(path, required=("time",)):
    """CSV with a header row ('#' lines skipped) -> dict of float arrays."""
    try:
        with open(path, newline="") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}")
    rows = list(csv.reader(lines))
    if not rows:
        raise InputError(f"{path}: empty file")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    body = [r for r in rows[1:] if len(r) >= len(header)]  # skip a truncated last row
    cols = {}
    for k, h in enumerate(header):
        cols[h] = np.array([to_float(r[k]) for r in body], dtype=float)
    return cols


def to_float(s):
    try:
        return float(s)
    except ValueError:
        return math.nan


def load_fronts(path, a, g):
    """diagnostics.csv -> {'t', 'T', 'fluid', 'solid'} (fronts in m; None if absent), time-sorted."""
    d = read_table(path)
    order = np.argsort(d["time"], kind="stable")
    t = d["time"][order]
    if np.count_nonzero(np.isfinite(t)) < 2:
        raise InputError(f"{path}: fewer than two usable rows")
    fronts = {"t": t, "T": t * math.sqrt(2.0 * g / a)}
    for phase in ("fluid", "solid"):
        col = d.get(f"front_{phase}")
        has = col is not None and np.isfinite(col).any()
        fronts[phase] = col[order] if has else None
    if fronts["fluid"] is None and fronts["solid"] is None:
        raise InputError(f"{path}: neither front_fluid nor front_solid has a value")
    return fronts


def load_experiment(path):
    e = read_table(path, ("T", "Z"))
    order = np.argsort(e["T"])
    return e["T"][order], e["Z"][order]


# ---------------------------------------------------------------- analysis


def interp_at(Tq, T, Z):
    """Z at Tq, linear between the finite samples; nan outside them."""
    ok = np.isfinite(T) & np.isfinite(Z)
    if np.count_nonzero(ok) < 2:
        return np.full(np.shape(Tq), math.nan)
    T, Z = T[ok], Z[ok]
    Zq = np.interp(Tq, T, Z)
    return np.where((Tq >= T[0]) & (Tq <= T[-1]), Zq, math.nan)


def martin_moyce_diff(T, Z, exp_T, exp_Z):
    """(max |Z - Z_exp| / Z_exp over the covered points with T in [T_MIN, T_MAX], covered, total)."""
    sel = (exp_T >= T_MIN) & (exp_T <= T_MAX)
    Zs = interp_at(exp_T[sel], T, Z)
    rel = np.abs(Zs - exp_Z[sel]) / exp_Z[sel]
    covered = np.isfinite(rel)
    worst = float(rel[covered].max()) if covered.any() else math.nan
    return worst, int(covered.sum()), int(sel.sum())


def bed_toe_verdict(t, fluid, solid, t_from, x_end=math.inf):
    """('yes'|'no'|'n/a', outputs compared, outputs skipped, min margin, its time).

    fluid and solid are the fronts' leading edges (the liquid's: its front
    particle's centre plus dx/2, as front_solid is the grain's centre plus its
    radius). Outputs once the liquid has reached x_end (the far wall, less a
    few particle spacings) are not compared: both fronts then lie at the wall."""
    if fluid is None or solid is None:
        return "n/a", 0, 0, math.nan, math.nan
    late = (t > t_from) & ~(np.maximum.accumulate(np.nan_to_num(fluid, nan=-np.inf)) >= x_end)
    both = late & np.isfinite(fluid) & np.isfinite(solid)
    n, skipped = int(both.sum()), int((late & ~both).sum())
    if n == 0:
        return "n/a", 0, skipped, math.nan, math.nan
    margin = fluid[both] - solid[both]
    k = int(np.argmin(margin))
    verdict = "yes" if margin[k] >= 0.0 else "no"
    return verdict, n, skipped, float(margin[k]), float(t[both][k])


def fmt(v):
    return "nan" if not np.isfinite(v) else f"{v:.4f}"


def report_fronts(fr, water):
    """The solid_liquid_front lines: Z of each front at T_REPORT (nan outside the run)."""
    Tq = np.array(T_REPORT)
    cols = [("Z_fluid", fr["fluid"]), ("Z_solid", fr["solid"])]
    zs = {k: (interp_at(Tq, fr["T"], v / fr["a"]) if v is not None else np.full(Tq.shape, math.nan))
          for k, v in cols}
    if water is not None:
        zs["Z_water"] = interp_at(Tq, water["T"], water["fluid"] / water["a"])
    for i, T in enumerate(Tq):
        vals = " ".join(f"{k}={fmt(z[i])}" for k, z in zs.items())
        print(f"solid_liquid_front: T={T:g} {vals}")


# ---------------------------------------------------------------- snapshots


def pvd_frames(outdir, name):
    """[(time, path)] of OUTDIR/NAME.pvd, or None if there is no such file."""
    path = os.path.join(outdir, f"{name}.pvd")
    if not os.path.isfile(path):
        return None
    try:
        frames = vtp.frames(path)
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot read: {e}")
    return [(t, os.path.join(outdir, html.unescape(f))) for t, f in frames] or None


def nearest(frames, t):
    return min(frames, key=lambda f: abs(f[0] - t)) if frames else None


def read_frame(path):
    try:
        return vtp.read_points(path)
    except (OSError, ValueError, KeyError, IndexError) as e:
        raise InputError(f"{path}: cannot read: {e}")


def pick_snapshots(outdir, times):
    """[{'t', 'fluid': (t, data)|None, 'solid': ...}] for each requested time."""
    frames = {ph: pvd_frames(outdir, ph) for ph in ("fluid", "solid")}
    if frames["fluid"] is None and frames["solid"] is None:
        return []
    snaps = []
    for t in times:
        snap = {"t": t}
        words = [f"snapshot: t_req={t:g}"]
        for ph, fl in frames.items():
            f = nearest(fl, t)
            snap[ph] = None if f is None else (f[0], read_frame(f[1]))
            if f is not None:
                words.append(f"{ph}={os.path.basename(f[1])} (t={f[0]:g})")
                if abs(f[0] - t) > 0.5 * frame_spacing(fl):
                    print(f"{NAME}: no {ph} frame near t = {t:g} s; the nearest is at t = {f[0]:g} s",
                          file=sys.stderr)
        print(" ".join(words))
        snaps.append(snap)
    return snaps


def frame_spacing(frames):
    ts = np.array([f[0] for f in frames])
    return float(np.median(np.diff(ts))) if ts.size > 1 else 0.0


def tank_extent(outdir, snaps, xlim, zlim):
    """x and z limits: the options, else walls.vtp's bounding box, else the particles' extents."""
    if xlim and zlim:
        return xlim, zlim
    walls = os.path.join(outdir, "walls.vtp")
    if os.path.isfile(walls):
        P = read_frame(walls).get("Points")
        if P is not None and len(P):
            lo, hi = P.min(axis=0), P.max(axis=0)
            return xlim or (lo[0], hi[0]), zlim or (lo[2], hi[2])
    pts = [s[ph][1]["Points"] for s in snaps for ph in ("fluid", "solid") if s[ph] is not None]
    pts = [p for p in pts if len(p)]
    hi = np.max([p.max(axis=0) for p in pts], axis=0) if pts else np.array([1.0, 1.0, 1.0])
    return xlim or (0.0, hi[0]), zlim or (0.0, hi[2])


# ---------------------------------------------------------------- plots


def pyplot():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"{NAME}: matplotlib not available, no plots written", file=sys.stderr)
        return None
    return plt


def save(fig, plt, png, what):
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    fig.savefig(png, dpi=150)
    plt.close(fig)
    print(f"plot: {png} ({what})")


def plot_fronts(plt, png, fr, water, exp_T, exp_Z, snap_times):
    a, k = fr["a"], math.sqrt(2.0 * fr["g"] / fr["a"])
    T_end = max([3.5, float(np.nanmax(fr["T"]))] + ([float(np.nanmax(water["T"]))] if water else []))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    show = exp_T <= T_end * 1.05
    ax.plot(exp_T[show], exp_Z[show], "ko", ms=5, label="Martin & Moyce (1952), water only, $n^2=2$")
    if water is not None:
        ax.plot(water["T"], water["fluid"] / water["a"], "--", color="tab:blue", lw=1.2,
                label="demsph, water only: liquid front")
    if fr["fluid"] is not None:
        ax.plot(fr["T"], fr["fluid"] / a, "-", color="tab:blue", lw=1.6, label="demsph: liquid front")
    if fr["solid"] is not None:
        ax.plot(fr["T"], fr["solid"] / a, "-", color="saddlebrown", lw=1.6, label="demsph: bed toe (grains)")
    ax.axvspan(T_MIN, T_MAX, color="tab:blue", alpha=0.06, lw=0)
    for t in snap_times:
        ax.axvline(t * k, color="0.6", ls=":", lw=0.8)
    top = ax.secondary_xaxis("top", functions=(lambda T: T / k, lambda t: t * k))
    top.set_xlabel("t [s]  (dotted: snapshots)")
    ax.set_xlim(0, T_end)
    ax.set_ylim(bottom=0)
    ax.set_xlabel(r"$T = t\,\sqrt{2g/a}$")
    ax.set_ylabel(r"$Z = x_\mathrm{front}/a$")
    ax.set_title(f"Solid-liquid dam break, a = {a:g} m (shaded: T in [{T_MIN:g}, {T_MAX:g}])", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    save(fig, plt, png, "fronts")


def points_per_metre(fig, ax, xlim):
    ax.apply_aspect()
    width_in = ax.get_position().width * fig.get_figwidth()
    return width_in * 72.0 / (xlim[1] - xlim[0])


def draw_snapshot(fig, ax, snap, xlim, dx):
    ppm = points_per_metre(fig, ax, xlim)
    if snap["fluid"] is not None:
        P = snap["fluid"][1]["Points"]
        s = (dx * ppm) ** 2 if dx else 2.0
        ax.scatter(P[:, 0], P[:, 2], s=s, c="tab:blue", alpha=0.35, lw=0, zorder=1)
    if snap["solid"] is not None:
        d = snap["solid"][1]
        P = d["Points"]
        s = (d["diameter"] * ppm) ** 2 if "diameter" in d else 4.0
        ax.scatter(P[:, 0], P[:, 2], s=s, c="peru", edgecolors="saddlebrown",
                   linewidths=0.2, alpha=0.9, zorder=2)
    got = [f"{ph} t = {snap[ph][0]:.3g} s" for ph in ("fluid", "solid") if snap[ph] is not None]
    ax.set_title(f"t = {snap['t']:g} s  (frames: {', '.join(got)})", fontsize=9)


def plot_snapshots(plt, png, snaps, xlim, zlim, dx):
    panel_h = 6.2 * (zlim[1] - zlim[0]) / (xlim[1] - xlim[0]) + 0.7  # inches: the tank's aspect + labels
    fig, axes = plt.subplots(len(snaps), 1, figsize=(7.0, panel_h * len(snaps) + 0.3), squeeze=False)
    axes = axes[:, 0]
    for ax in axes:
        ax.set_xlim(*xlim)
        ax.set_ylim(*zlim)
        ax.set_aspect("equal", adjustable="box")
        ax.set_ylabel("z [m]")
    axes[-1].set_xlabel("x [m]  (blue: liquid, brown: grains)")
    fig.tight_layout()
    for ax, snap in zip(axes, snaps):
        draw_snapshot(fig, ax, snap, xlim, dx)
    save(fig, plt, png, "side views")


# ---------------------------------------------------------------- driver


def run_demsph(args):
    cmd = [args.demsph, "run", args.case, "-o", args.out]
    for s in args.set:
        cmd += ["--set", s]
    print("+ " + " ".join(cmd), flush=True)
    try:
        rc = subprocess.call(cmd)
    except OSError as e:
        raise InputError(f"{args.demsph}: cannot run: {e.strerror} (build it first, or pass --demsph)")
    if rc != 0:
        raise InputError(f"demsph exited with status {rc} for {args.out}")


def load_water(path, a):
    g, _ = gravity_of(os.path.dirname(os.path.abspath(path)))
    w = load_fronts(path, a, g)
    if w["fluid"] is None:
        raise InputError(f"{path}: no front_fluid values")
    w.update(a=a, g=g)
    return w


def analyse(args):
    """Everything after the run; returns the exit status."""
    exp_T, exp_Z = load_experiment(args.exp)
    g, g_src = gravity_of(args.out)
    diag = os.path.join(args.out, "diagnostics.csv")
    fr = load_fronts(diag, args.a, g)
    fr.update(a=args.a, g=g)
    water = load_water(args.water_diag, args.a) if args.water_diag else None
    print(f"[{args.out}] g = {g:.6g} m/s^2 ({g_src}), a = {args.a:g} m, "
          f"t in [{np.nanmin(fr['t']):g}, {np.nanmax(fr['t']):g}] s, "
          f"phases: {', '.join(p for p in ('fluid', 'solid') if fr[p] is not None)}")

    report_fronts(fr, water)
    if fr["fluid"] is not None:
        diff, n, n_all = martin_moyce_diff(fr["T"], fr["fluid"] / args.a, exp_T, exp_Z)
        print(f"front_fluid_vs_martin_moyce_max_rel_diff={fmt(diff)} (T in [{T_MIN:g},{T_MAX:g}], "
              f"{n} of {n_all} points; informational)")
    else:
        print("front_fluid_vs_martin_moyce_max_rel_diff=nan (no liquid front)")
    if water is not None:
        diff, n, n_all = martin_moyce_diff(water["T"], water["fluid"] / args.a, exp_T, exp_Z)
        print(f"water_run_vs_martin_moyce_max_rel_diff={fmt(diff)} ({n} of {n_all} points)")

    snaps = pick_snapshots(args.out, args.snapshots)
    plt = pyplot()
    if plt is not None:
        plot_fronts(plt, args.png or os.path.join(args.out, "fronts.png"), fr, water, exp_T, exp_Z,
                    [s["t"] for s in snaps])
        if snaps:
            xlim, zlim = tank_extent(args.out, snaps, args.xlim, args.zlim)
            dx = to_float(dx_of(args.out) or "nan")
            plot_snapshots(plt, args.snapshots_png or os.path.join(args.out, "snapshots.png"), snaps,
                           xlim, zlim, dx if dx > 0 else None)
        else:
            print(f"{NAME}: no fluid.pvd or solid.pvd in {args.out}: no snapshots", file=sys.stderr)

    dx = to_float(dx_of(args.out) or "nan")
    half = 0.5 * dx if dx > 0 else 0.0
    edge = fr["fluid"] + half if fr["fluid"] is not None else None
    x_end = math.inf
    try:
        x_end = tank_extent(args.out, snaps, args.xlim, args.zlim)[0][1] - 4.0 * (dx if dx > 0 else 0.0)
    except Exception:  # no walls.vtp and no snapshots: compare every output
        pass
    verdict, n, skipped, margin, t_m = bed_toe_verdict(fr["t"], edge, fr["solid"], args.check_from, x_end)
    detail = f"{n} outputs with t > {args.check_from:g} s compared"
    if skipped:
        detail += f", {skipped} without both fronts skipped"
    if n:
        detail += (f"; min (front_fluid + dx/2) - front_solid = {margin:.4g} m at t = {t_m:g} s, "
                   f"until the liquid reaches x = {x_end:.4g} m")
    elif fr["fluid"] is None or fr["solid"] is None:
        detail = "one phase only: nothing to compare"
    print(f"liquid_front_ahead_of_bed_toe={verdict} ({detail})")
    return 1 if verdict == "no" and not args.no_fail else 0


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--demsph", default="build/demsph", help="program to run (default build/demsph)")
    p.add_argument("--case", default="cases/dambreak-solid-liquid.yaml", help="case file")
    p.add_argument("--out", default="results/validation-dambreak-solid-liquid", help="output directory")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="passed through to demsph as --set KEY=VALUE (repeatable)")
    p.add_argument("--no-run", action="store_true", help="only analyse an existing OUTDIR")
    p.add_argument("--a", type=float, default=0.05, help="column width a [m] (default 0.05)")
    p.add_argument("--water-diag", metavar="CSV",
                   help="diagnostics.csv of a pure-water run of the same column (dashed line)")
    p.add_argument("--snapshots", type=float, nargs="+", default=[0.1, 0.2, 0.4], metavar="T",
                   help="times [s] of the side views (default 0.1 0.2 0.4)")
    p.add_argument("--png", help="fronts plot (default OUTDIR/fronts.png)")
    p.add_argument("--snapshots-png", help="side views (default OUTDIR/snapshots.png)")
    p.add_argument("--xlim", type=float, nargs=2, metavar=("LO", "HI"),
                   help="x range of the side views [m] (default: walls.vtp's extent)")
    p.add_argument("--zlim", type=float, nargs=2, metavar=("LO", "HI"),
                   help="z range of the side views [m] (default: walls.vtp's extent)")
    p.add_argument("--check-from", type=float, default=0.05, metavar="T",
                   help="compare the fronts at outputs with t > T [s] (default 0.05)")
    p.add_argument("--exp", default=DEFAULT_EXP, help="experimental data (CSV with T,Z)")
    p.add_argument("--no-fail", action="store_true", help="exit 0 whatever the verdict")
    return p.parse_args()


def main():
    args = parse_args()
    try:
        if not args.a > 0:
            raise InputError("--a must be > 0")
        if not args.no_run:
            run_demsph(args)
        return analyse(args)
    except InputError as e:
        print(f"{NAME}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
