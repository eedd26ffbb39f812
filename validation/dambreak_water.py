#!/usr/bin/env python3
"""Water dam break against Martin & Moyce (1952): surge-front position.

Runs `demsph run CASE -o OUTDIR` (once, or once per --dx for a resolution
study), reads OUTDIR/diagnostics.csv, non-dimensionalises the front position
as Z = front_fluid / a and the time as T = t * sqrt(2 g / a), interpolates the
simulated Z at each experimental T in [0.5, 3] and compares.

Prints one parseable line per resolution:
    dambreak_front_max_rel_err=0.0xx (T in [0.5,3], N points, dx=...)
and exits 0 if the finest resolution is within the tolerance (10 %), else 1
(--no-fail: always 0 once the analysis ran). Exit 2: the run or the input
files could not be used at all.

See validation/README.md.
"""
import argparse
import csv
import math
import os
import re
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_EXP = os.path.join(HERE, "data", "martin-moyce-1952.csv")
T_MIN, T_MAX = 0.5, 3.0
G_DEFAULT = 9.81


def fail(msg, code=2):
    print(f"dambreak_water: {msg}", file=sys.stderr)
    sys.exit(code)


def read_table(path, required):
    """CSV with a header row (lines starting with '#' skipped) -> dict of float arrays."""
    try:
        with open(path, newline="") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as e:
        fail(f"{path}: cannot read: {e.strerror}")
    rows = list(csv.reader(lines))
    if not rows:
        fail(f"{path}: empty file")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        fail(f"{path}: missing column(s) {', '.join(missing)} (header: {','.join(header)})")
    cols = {h: [] for h in header}
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) < len(header):
            continue  # a truncated last row (the file is rewritten atomically, but be lenient)
        for h, v in zip(header, row):
            try:
                cols[h].append(float(v))
            except ValueError:
                cols[h].append(math.nan)
    return {h: np.asarray(v, dtype=float) for h, v in cols.items()}


def case_value(used_case, pattern):
    """First match of `pattern` in OUTDIR/used_case.yaml (None if absent)."""
    if not os.path.isfile(used_case):
        return None
    with open(used_case) as fh:
        text = fh.read()
    m = re.search(pattern, text, re.MULTILINE)
    return m.group(1) if m else None


def gravity_of(outdir):
    s = case_value(os.path.join(outdir, "used_case.yaml"), r"^\s*gravity:\s*\[([^\]]*)\]")
    if s is None:
        return G_DEFAULT, "default"
    try:
        g = [float(v) for v in s.split(",") if v.strip()]
    except ValueError:
        return G_DEFAULT, "default (unparsed gravity)"
    mag = math.sqrt(sum(v * v for v in g))
    if not mag > 0:
        return G_DEFAULT, "default (zero gravity in case)"
    return mag, "used_case.yaml"


def dx_of(outdir):
    # `dx:` inside the fluid section: the first `dx:` after `fluid:`.
    path = os.path.join(outdir, "used_case.yaml")
    s = case_value(path, r"^fluid:\s*\n(?:[ \t]+.*\n|\s*\n)*?[ \t]+dx:\s*([-+0-9.eE]+)")
    if s is None:
        s = case_value(path, r"^\s*dx:\s*([-+0-9.eE]+)")
    return s


def run_demsph(args, outdir, dx):
    cmd = [args.demsph, "run", args.case, "-o", outdir]
    for s in args.set:
        cmd += ["--set", s]
    if dx is not None:
        cmd += ["--set", f"fluid.dx={dx:g}"]
    print("+ " + " ".join(cmd), flush=True)
    try:
        rc = subprocess.call(cmd)
    except OSError as e:
        fail(f"{args.demsph}: cannot run: {e.strerror} (build it first, or pass --demsph)")
    if rc != 0:
        fail(f"demsph exited with status {rc} for {outdir}")


def analyse(outdir, a, exp_T, exp_Z, dx_label, tol):
    diag = os.path.join(outdir, "diagnostics.csv")
    d = read_table(diag, ["time", "front_fluid"])
    g, g_src = gravity_of(outdir)
    t = d["time"]
    front = d["front_fluid"]
    ok = np.isfinite(t) & np.isfinite(front)
    t, front = t[ok], front[ok]
    if t.size < 2:
        fail(f"{diag}: fewer than two usable rows")
    order = np.argsort(t, kind="stable")
    t, front = t[order], front[order]
    T = t * math.sqrt(2.0 * g / a)
    Z = front / a

    if dx_label is None:
        dx_label = dx_of(outdir) or "?"
    sel = (exp_T >= T_MIN) & (exp_T <= T_MAX)
    Te, Ze = exp_T[sel], exp_Z[sel]
    print(f"[{outdir}] g = {g:.6g} m/s^2 ({g_src}), a = {a:g} m, dx = {dx_label}, "
          f"simulated T in [{T[0]:.3f}, {T[-1]:.3f}]")
    for col in ("n_fluid", "lost", "wall_clamps"):
        if col in d and d[col].size:
            print(f"  {col}: first {d[col][0]:g}, last {d[col][-1]:g}")
    if Te.size == 0:
        fail(f"no experimental points with T in [{T_MIN}, {T_MAX}]")
    covered = (Te >= T[0]) & (Te <= T[-1])
    if not covered.all():
        print(f"  simulation does not cover T = {', '.join(f'{v:.3f}' for v in Te[~covered])} "
              f"(it spans T in [{T[0]:.3f}, {T[-1]:.3f}]): counted as failed")
    Zs = np.interp(Te, T, Z)
    rel = np.where(covered, np.abs(Zs - Ze) / Ze, np.inf)
    print("       T     Z_exp     Z_sim   rel_err")
    for Ti, ze, zs, r, c in zip(Te, Ze, Zs, rel, covered):
        zs_s = f"{zs:9.4f}" if c else "        -"
        r_s = f"{r:9.4f}" if c else "  (no data)"
        flag = "" if r <= tol else "  > tol"
        print(f"  {Ti:6.3f} {ze:9.4f} {zs_s} {r_s}{flag}")
    max_rel = float(np.max(rel))
    print(f"dambreak_front_max_rel_err={max_rel:.3f} (T in [{T_MIN:g},{T_MAX:g}], "
          f"{Te.size} points, dx={dx_label})")
    return {"T": T, "Z": Z, "max_rel": max_rel, "dx": dx_label, "outdir": outdir}


def plot(png, results, exp_T, exp_Z, tol):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("dambreak_water: matplotlib not available, no plot written", file=sys.stderr)
        return
    t_end = max([3.5] + [float(r["T"][-1]) for r in results])
    show = exp_T <= t_end * 1.05
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    Tb = exp_T[show]
    Zb = exp_Z[show]
    ax.fill_between(Tb, Zb * (1 - tol), Zb * (1 + tol), color="0.85",
                    label=f"experiment ±{tol * 100:g} %")
    ax.plot(Tb, Zb, "ko", ms=5, label="Martin & Moyce (1952), $n^2=2$")
    for r in results:
        ax.plot(r["T"], r["Z"], "-", lw=1.5,
                label=f"demsph, dx = {r['dx']} (max err {r['max_rel'] * 100:.1f} %)")
    ax.axvspan(T_MIN, T_MAX, color="tab:blue", alpha=0.06, lw=0)
    ax.axvline(T_MIN, color="tab:blue", ls=":", lw=0.8)
    ax.axvline(T_MAX, color="tab:blue", ls=":", lw=0.8)
    ax.set_xlim(0, t_end)
    ax.set_ylim(bottom=0)
    ax.set_xlabel(r"$T = t\,\sqrt{2g/a}$")
    ax.set_ylabel(r"$Z = z/a$ (surge front)")
    ax.set_title("Water dam break: surge front (compared for T in [0.5, 3])")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    d = os.path.dirname(os.path.abspath(png))
    os.makedirs(d, exist_ok=True)
    fig.savefig(png, dpi=150)
    plt.close(fig)
    print(f"plot: {png}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--demsph", default="build/demsph", help="program to run (default build/demsph)")
    p.add_argument("--case", default="cases/dambreak-water.yaml", help="case file")
    p.add_argument("--out", default="results/validation-dambreak-water",
                   help="output directory (suffixed -dxVALUE per resolution with --dx)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="passed through to demsph as --set KEY=VALUE (repeatable)")
    p.add_argument("--no-run", action="store_true", help="only analyse existing output directories")
    p.add_argument("--a", type=float, default=0.05715, help="column width a [m] (default 0.05715)")
    p.add_argument("--dx", type=float, nargs="+", metavar="DX",
                   help="resolution study: one run per value with --set fluid.dx=DX")
    p.add_argument("--png", help="plot path (default OUT/dambreak_front.png)")
    p.add_argument("--exp", default=DEFAULT_EXP, help="experimental data (CSV with T,Z)")
    p.add_argument("--tol", type=float, default=0.10, help="pass threshold on the max relative error")
    p.add_argument("--no-fail", action="store_true", help="exit 0 whatever the error")
    args = p.parse_args()

    if not args.a > 0:
        fail("--a must be > 0")
    exp = read_table(args.exp, ["T", "Z"])
    exp_T, exp_Z = exp["T"], exp["Z"]
    order = np.argsort(exp_T)
    exp_T, exp_Z = exp_T[order], exp_Z[order]

    runs = [(args.out, None)] if not args.dx else [(f"{args.out}-dx{dx:g}", dx) for dx in args.dx]
    results = []
    for outdir, dx in runs:
        if not args.no_run:
            run_demsph(args, outdir, dx)
        results.append(analyse(outdir, args.a, exp_T, exp_Z,
                               None if dx is None else f"{dx:g}", args.tol))

    png = args.png or os.path.join(args.out, "dambreak_front.png")
    plot(png, results, exp_T, exp_Z, args.tol)

    # The finest resolution decides (coarser ones of a study are informative).
    if args.dx:
        decisive = results[int(np.argmin(args.dx))]
    else:
        decisive = results[0]
    passed = decisive["max_rel"] <= args.tol
    print(f"{'PASS' if passed else 'FAIL'}: max relative error {decisive['max_rel'] * 100:.1f} % "
          f"({'<=' if passed else '>'} {args.tol * 100:g} %) at dx = {decisive['dx']}")
    sys.exit(0 if passed or args.no_fail else 1)


if __name__ == "__main__":
    main()
