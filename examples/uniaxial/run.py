#!/usr/bin/env python3
"""Uniaxial tension or compression of the paper's calibration sample (section 3, Figs. 3-4).

Makes the packing, runs in.uniaxial through the lammps Python module (or mpirun with --np),
then writes to --out: stress_strain.csv (every load step), breaks.txt (every removed beam),
uniaxial.json (E, nu, peak stress, strain at peak, broken beams, wall time), stress_strain.png,
and fields.png (axial stress before and after failure, and the crack pattern, like Fig. 3).

    ./hfrac python examples/uniaxial/run.py --mode tension --out out/tension
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(TOP, "python"))

PAPER = {"tension": {"E": 1.6, "nu": 0.25, "peak_stress": 2.74e-3, "strain_at_peak": 1.75e-3},
         "compression": {"E": 1.6, "nu": 0.25, "peak_stress": 2.20e-2, "strain_at_peak": 1.4e-2}}


def run(args):
    from hfrac.packing import pack, write_triangles
    from hfrac import write_data
    os.makedirs(args.out, exist_ok=True)
    data = os.path.join(args.out, f"sample{args.packing_seed}.data")
    if not os.path.exists(data):
        net = pack(args.width, args.height, seed=args.packing_seed)
        write_data(data, net)
        write_triangles(data + ".triangles", net)
    var = {"data": data, "seed": args.seed, "sign": 1 if args.mode == "tension" else -1,
           "de": args.de, "steps": args.steps, "tol": args.tol, "method": args.method,
           "compress": args.compression, "out": args.out, "potdir": args.potdir,
           "pot": args.pot, "maxiter": args.maxiter, "rewind": args.rewind,
           "unconverged": args.unconverged, "loose": args.loose, "hold": args.hold,
           "midstop": args.midstop}
    cmd = sum((["-var", k, str(v)] for k, v in var.items()), [])
    log = os.path.join(args.out, "log.lammps")
    t0 = time.perf_counter()
    if args.np > 1:
        subprocess.run(["mpirun", "-np", str(args.np), "lmp", "-in", os.path.join(HERE, "in.uniaxial"),
                        "-log", log, "-screen", "none"] + cmd, check=True)
    else:
        from lammps import lammps
        lmp = lammps(cmdargs=["-log", log, "-screen", "none", "-nocite"] + cmd)
        lmp.file(os.path.join(HERE, "in.uniaxial"))
        lmp.close()
    return time.perf_counter() - t0


def analyse(args, wall):
    from hfrac.calibrate import properties
    csv = os.path.join(args.out, "stress_strain.csv")
    s = np.loadtxt(csv, delimiter=",", skiprows=1)
    p = properties(csv, 1.0 if args.mode == "tension" else -1.0)
    ip = p["peak_step"]     # one row per load step from step 0
    res = {"mode": args.mode, "E": p["E"], "nu": p["nu"], "peak_stress": p["peak_stress"],
           "strain_at_peak": p["strain_at_peak"], "broken_at_peak": p["broken_at_peak"],
           "broken_total": int(s[-1, 4]), "load_steps": p["load_steps"], "wall_time_s": wall,
           "post_peak_drop": p["drop_at_end"],
           # the top band's load (column 11): the drop midstop ends on
           "load_drop_at_end": float(1 - s[-1, 10] / s[:, 10].max()) if s.shape[1] > 10 else None,
           "seed": args.seed, "packing_seed": args.packing_seed, "de": args.de, "tol": args.tol,
           "method": args.method, "compression_in_eq3": args.compression, "ranks": args.np,
           "pot": args.pot, "maxiter": args.maxiter, "rewind": args.rewind,
           "unconverged": args.unconverged, "unconverged_relaxations": unconverged(args.out),
           "first_unconverged_step": first_unconverged(s, args.tol),
           "loose_max": args.loose, "hold": args.hold, "midstop": args.midstop,
           "loose_at_end": int(s[-1, 9]) if s.shape[1] > 9 else None,
           "discs": discs(args.out)}
    with open(os.path.join(args.out, "uniaxial.json"), "w") as f:
        json.dump(res, f, indent=1)
    return res, s, ip


def first_unconverged(s, tol):
    """The first load step that ended above the tolerance (None: none did)."""
    bad = s[s[:, 7] > tol]
    return int(bad[0, 0]) if len(bad) else None


def discs(out):
    """The number of discs (from the log)."""
    for line in open(os.path.join(out, "log.lammps")):
        if line.strip().endswith(" atoms") and line.strip().split()[0].isdigit():
            return int(line.split()[0])
    return None


def unconverged(out):
    """Relaxations that stopped above the tolerance (fix hfrac/relax's end-of-run line)."""
    from hfrac.run import log_times
    return log_times(os.path.join(out, "log.lammps"))["unconverged_relaxations"]


def plots(args, res, s, ip):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle
    sign = 1.0 if args.mode == "tension" else -1.0
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.plot(sign * s[:, 1] * 100, sign * s[:, 3], "k.-", ms=3)
    p = PAPER[args.mode]
    ax.plot([p["strain_at_peak"] * 100], [p["peak_stress"]], "r*", ms=10, label="paper peak")
    ax.set_xlabel(f"axial {'tensile' if sign > 0 else 'compressive'} strain (%)")
    ax.set_ylabel("axial stress (dimensionless)")
    ax.set_title(f"{args.mode}: E = {res['E']:.3f}, nu = {res['nu']:.3f}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "stress_strain.png"), dpi=120)
    plt.close(fig)

    frames = read_dump(os.path.join(args.out, "discs.dump"))
    peak_step = s[ip, 0]
    before = max((f for f in frames if f[0] < peak_step + 1), key=lambda f: f[0])
    after = frames[-1]
    breaks = np.loadtxt(os.path.join(args.out, "breaks.txt"), ndmin=2)
    fig, axs = plt.subplots(1, 3, figsize=(10, 6.5))
    vmax = np.percentile(np.abs(before[1][:, 4] / (np.pi * before[1][:, 3] ** 2)), 99)
    for ax, (st, a), title in zip(axs[:2], (before, after), ("before failure", "after failure")):
        patches = [Circle((x, y), r) for x, y, r in a[:, 1:4]]
        pc = PatchCollection(patches, cmap="jet", linewidths=0)
        pc.set_array(a[:, 4] / (np.pi * a[:, 3] ** 2))
        pc.set_clim(-vmax if sign < 0 else 0, vmax if sign > 0 else 0)
        ax.add_collection(pc)
        ax.set_title(f"axial stress, {title}\n(step {int(st)})", fontsize=9)
        fig.colorbar(pc, ax=ax, shrink=0.6)
    ax = axs[2]
    if len(breaks):
        ax.scatter(breaks[:, 4], breaks[:, 5], s=3, c=breaks[:, 0], cmap="viridis")
    ax.set_title(f"crack pattern: {len(breaks)} broken beams\n(colour: load step)", fontsize=9)
    for ax in axs:
        ax.set_aspect("equal")
        ax.set_xlim(after[1][:, 1].min() - 1, after[1][:, 1].max() + 1)
        ax.set_ylim(after[1][:, 2].min() - 1, after[1][:, 2].max() + 1)
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "fields.png"), dpi=110)
    plt.close(fig)


def read_dump(path):
    frames, lines = [], open(path).read().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            st = int(lines[k + 1])
            n = int(lines[k + 3])
            rows = np.array([[float(v) for v in l.split()] for l in lines[k + 9:k + 9 + n]])
            frames.append((st, rows))
            k += 9 + n
        else:
            k += 1
    return frames


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mode", choices=("tension", "compression"), default="tension")
    ap.add_argument("--seed", type=int, default=1, help="seed of the beam constants")
    ap.add_argument("--packing-seed", type=int, default=1)
    ap.add_argument("--width", type=float, default=50.0)
    ap.add_argument("--height", type=float, default=100.0)
    ap.add_argument("--de", type=float, default=None, help="axial strain per load step")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--tol", type=float, default=1e-6)
    ap.add_argument("--method", default="newton")
    ap.add_argument("--compression", default="no", help="compressive strain counts in eq. 3")
    ap.add_argument("--pot", default="huang2013", help="parameter set in --potdir")
    ap.add_argument("--potdir", default=os.path.join(TOP, "potentials"),
                    help="folder of the parameter sets (default potentials/)")
    ap.add_argument("--maxiter", type=int, default=None,
                    help="Newton iterations per relaxation (default 100; compression 20)")
    ap.add_argument("--rewind", default="no",
                    help="cut a load step back to the load at which the first beam fails")
    ap.add_argument("--unconverged", default=None,
                    help="error or continue: a relaxation above tol stops the run, or ends it "
                         "after that load step (default error; compression continue)")
    ap.add_argument("--loose", type=float, default=0.1,
                    help="end once more than this fraction of the discs is in loose pieces "
                         "(held where they came loose; default 0.1)")
    ap.add_argument("--hold", default="hold",
                    help='loose pieces: hold (default), free (held, without contacts) or "tether K" '
                         '(fix hfrac/relax loose)')
    ap.add_argument("--midstop", default=None, choices=["yes", "no"],
                    help="end within an avalanche at the 50 %% drop (in.uniaxial midstop; "
                         "default no; compression yes)")
    ap.add_argument("--np", type=int, default=1)
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    args = ap.parse_args(argv)
    for name in ("width", "height", "de", "tol"):
        v = getattr(args, name)
        if v is not None and not (math.isfinite(v) and v > 0.0):
            ap.error(f"--{name} must be a positive number, not {v}")
    if (args.steps is not None and args.steps < 1) or args.np < 1 or \
            (args.maxiter is not None and args.maxiter < 1):
        ap.error("--steps, --maxiter and --np must be at least 1")
    if args.de is None:
        args.de = 2e-5 if args.mode == "tension" else 1e-4
    if args.steps is None:
        args.steps = 400
    if args.maxiter is None:
        args.maxiter = 100
    if args.unconverged is None:
        # after the compressive peak, sliding and crushing blocks need not have a nearby
        # equilibrium: the run ends after the first load step that stops above tol (README)
        args.unconverged = "error" if args.mode == "tension" else "continue"
    if args.midstop is None:
        # in tension the whole avalanche is the crack of Fig. 3c and takes a few seconds; in
        # compression the rest of it, past the drop, is most of the run (README)
        args.midstop = "no" if args.mode == "tension" else "yes"
    args.out = os.path.abspath(args.out)
    wall = run(args)
    from hfrac.calibrate import CalibrationError
    try:
        res, s, ip = analyse(args, wall)
    except CalibrationError as e:    # a run that E and nu cannot be fitted to: one line
        sys.exit(f"run.py: error: {e}")
    if not args.no_plots:
        plots(args, res, s, ip)
    p = PAPER[args.mode]
    print(f"{args.mode}: E = {res['E']:.4g} (paper {p['E']}), nu = {res['nu']:.4g} (paper {p['nu']}), "
          f"peak stress = {res['peak_stress']:.4g} (paper {p['peak_stress']}), strain at peak = "
          f"{100 * res['strain_at_peak']:.4g} % (paper {100 * p['strain_at_peak']:.4g} %), broken at peak = "
          f"{res['broken_at_peak']}, total broken = {res['broken_total']}, wall time = {wall:.1f} s")
    print(f"output in {args.out}")
    return res


if __name__ == "__main__":
    main()
