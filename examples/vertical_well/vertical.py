#!/usr/bin/env python3
"""Hydraulic fracturing from a vertical well (section 4.1 of the paper, Figs. 5-7): runs
in.vertical for one or more cases and packing seeds, measures each pattern (hfrac.fracture)
and draws it.

  ./hfrac python examples/vertical_well/vertical.py --cases high half lowvisc --seeds 1 2 3 \
      --width 100 --out OUT [--np 2] [--movie] [--progress]

Cases (README.md): high (the high rate and the high viscosity, Figs. 6a and 7a), half (half
the rate, Fig. 6b), lowvisc (the high rate with 100 times lower viscosity: lambda 100 times
larger, Fig. 7b). --scheme paper solves them with the paper's staggered scheme instead (SCHEMES;
its runs are named paper_CASE). Writes OUT/CASE_sSEED/ (the run's files, result.json, pattern.png,
history.png, pngs/frame_*.png, growth.mp4 with ffmpeg, vtk/*.vtu) and OUT/summary.json, summary.md.
"""
import argparse
import json
import math
import os
import re
import sys
import time
import warnings

import numpy as np

from hfrac import fracture, packing, run as hrun
from hfrac.network import write_data
from hfrac.units import Scales

HERE = os.path.dirname(os.path.abspath(__file__))
INPUT = os.path.join(HERE, "in.vertical")
sys.path.insert(0, os.path.join(HERE, "..", "crack"))
import crack  # noqa: E402

# the rock and fluid of the paper's section 4.1: E0 = 30 GPa, c_T = 1e-9 1/Pa, k0 = 1e-19 m^2,
# mu = 1e-2 Pa s, lambda = 1e-8
ROCK = {"E0": 30e9, "ct": 1e-9, "k0": 1e-19, "mu": 1e-2}
LAMBDA = 1e-8
# the scene: a well of radius RW (disc centres) at the centre, hydrostatic confinement S, the
# wellbore's storage its area (c_f = c_T), residual aperture of a broken beam
RW = 2.0
S_CONF = 1e-3
APERTURE = 1e-3
# the high rate is chosen for K_m = 1 (toughness K_Ic, viscosity mu') and a plane-strain KGD
# M vertex reaching 0.35 of the width at time T_REACH of the 100 x 100 scene
K_M_HIGH = 1.0
T_REACH = 40.0
# how flow and mechanics are solved (README: the paper's scheme): coupled, this package's
# default (flow and relaxation iterated to convergence within each step, a cavitation floor,
# the pressure's force over each disc's dual cell); paper, the staggered scheme of the paper
# (the flow solved once at the start of each step, no floor, eq. 10's force, every aperture
# the geometry's: loose wall), dumped every step: most of its runs stop on an error (a relaxation above tol, a disc pushed out of the box,
# the confinement), and are measured at their last finished step
SCHEMES = {"coupled": {"hold": "free"},
           "paper": {"couple": "no", "cav": "no", "force": "yes", "dump": 1, "loose": "wall",
                     "hold": "hold"}}


def inputs(width, case, K_m_high=K_M_HIGH, pot="huang2013"):
    """The dimensionless inputs of a case (rate q, lam, km, fstore) and their physical
    equivalent (hfrac.units) with its dimensionless toughness K_m, for the beams of
    potentials/POT.hfrac (their lattice's E' and K_Ic: crack.LATTICES)."""
    E, K_Ic = crack.LATTICES[pot]["E"], crack.LATTICES[pot]["K_Ic"]
    fstore = 1.0 / (ROCK["ct"] * ROCK["E0"] / E)
    Kp = 4.0 * math.sqrt(2.0 / math.pi) * K_Ic
    # the high-rate case: E'^3 mu' Q = (K' / K_m)^4, and the M vertex L(T) = 0.35 x 100
    P = (Kp / K_m_high) ** 4 / E ** 3
    L = 0.35 * 100.0
    Q = crack.m_vertex_rate(L, T_REACH, E, P)    # volume rate
    mu_p = P / Q
    km = mu_p * LAMBDA / (12.0 * fstore)
    lam = LAMBDA
    if case == "half":
        Q *= 0.5
    elif case == "lowvisc":
        lam *= 100.0
    elif case != "high":
        raise ValueError(f"unknown case {case!r}: use high, half or lowvisc")
    mu_p = 12.0 * km * fstore / lam
    K_m = Kp * (E ** 3 * mu_p * Q) ** -0.25
    # the physical equivalent: the length unit from kmatrix = k0 / L*^2, the time unit from
    # lambda with the rock's k0 and the fluid's viscosity (mu 100 times lower for lowvisc)
    mu = ROCK["mu"] * LAMBDA / lam
    Lstar = math.sqrt(ROCK["k0"] / km)
    s = Scales.for_lambda(lam, ROCK["k0"], mu, ROCK["E0"], Lstar, ROCK["ct"], E)
    phys = {"E0_Pa": ROCK["E0"], "ct_per_Pa": ROCK["ct"], "k0_m2": ROCK["k0"], "mu_Pa_s": mu,
            "length_unit_m": Lstar, "time_unit_s": s.t, "stress_unit_Pa": s.stress,
            "rate_m2_per_s": s.rate_si(Q * fstore), "confining_stress_Pa": s.pressure_si(S_CONF),
            "sample_side_m": width * Lstar, "K_Ic_Pa_sqrt_m": K_Ic * s.stress * math.sqrt(Lstar)}
    return {"q": Q * fstore, "Q_volume": Q, "lam": lam, "km": km, "fstore": fstore,
            "mu_prime": mu_p, "K_m": K_m, "pot": pot, "physical": phys}


def run_case(out, case, width, seed, np_=1, steps=400, dt=0.5, progress=False, matrix="no",
             extra=None, K_m_high=K_M_HIGH):
    """Build the packing and run one case in out; returns the wall time."""
    os.makedirs(os.path.join(out, "frames"), exist_ok=True)
    data = os.path.join(out, "well.data")
    c = 0.5 * width
    if not os.path.exists(data):
        net = packing.pack(width, width, seed=seed, holes=[("circle", c, c, RW)])
        write_data(data, net)
        packing.write_triangles(data + ".triangles", net)
    par = inputs(width, case, K_m_high, (extra or {}).get("pot", "huang2013"))
    v = {"data": "well.data", "width": width, "xc": c, "yc": c, "rw": RW,
         "wstore": math.pi * RW * RW, "q": par["q"], "lam": par["lam"], "km": par["km"],
         "aperture": APERTURE, "fstore": par["fstore"], "s": S_CONF, "dt": dt, "steps": steps,
         "rstop": 0.35 * width, "matrix": matrix, "seed": seed,
         # a run shorter than the dump interval would end without a frame to measure
         "dump": min(10, steps)}
    v.update(extra or {})
    for f in ("breaks.txt", "steps.txt"):
        if os.path.exists(os.path.join(out, f)):
            os.remove(os.path.join(out, f))
    seen = [0, time.perf_counter()]
    watch = (lambda: progress_lines(os.path.join(out, "steps.txt"), seen, 0.35 * width,
                                    "farthest break")) if progress else None
    wall = hrun.run_input(out, INPUT, v, np_, watch)
    return wall, par


def progress_lines(steps_path, seen, stop, what):
    """Print the steps a run has written since the last call (time, wellbore pressure, broken
    beams, and the stop measure: the farthest or highest break); seen: [rows printed, start
    time]."""
    if not os.path.exists(steps_path):
        return
    with open(steps_path) as f:
        rows = [l.split() for l in f if l.strip() and not l.startswith("#")]
    for r in rows[seen[0]:]:
        if len(r) >= 8 and float(r[0]) > 0:
            print(f"  {time.perf_counter() - seen[1]:6.0f} s  time {float(r[0]):7.2f}  wellbore "
                  f"pressure {float(r[1]):.4g}  broken beams {int(float(r[5])):5d}  {what} "
                  f"{float(r[7]):5.1f} (stops at {stop:.0f})", flush=True)
    seen[0] = len(rows)


def write_json(path, obj):
    with open(path, "w") as f:
        json.dump(obj, f, indent=1)


def sealed_well(res, share=0.8, times=20.0):
    """A warning where the fluid stays in the wellbore: more than share of the injected volume
    there at the end, at a pressure above times the confining stress; None otherwise. At K_m 1
    the wellbore holds 11-43 % at the end, at most 7.6 times the stress. Seen a decade below
    the scene's K_m with loose wall, where the discs around the well come loose and, held with
    their gaps shut, seal it (README, A decade either side of K_m: 89-94 % at 380-760 times the
    stress; with loose open no run does; a run that reaches its stop radius right after
    breakdown holds most of its fluid in the wellbore too, at 9.5 times)."""
    e = res["efficiency"]
    p = res["wellbore_pressure"]["p"][-1]
    if not (e["injected"] > 0.0 and e["wellbore"] > share * e["injected"] and p > times * S_CONF):
        return None
    share_end = 100.0 * e["wellbore"] / e["injected"]
    return (f"{share_end:.0f} % of the injected fluid is still in the wellbore at the end, its "
            f"pressure {p:.3g} ({p / S_CONF:.0f} times the confining stress): the fractures do "
            f"not take it (README, A decade either side of K_m)")


def analyse(out, case, width, seed, wall, par, np_=1, failed=None):
    """Measures of a run at its last frame, written to result.json (failed: the error that
    stopped it)."""
    c = (0.5 * width, 0.5 * width)
    br = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    st = st[st[:, 0] > 0]
    prefix = os.path.join(out, "frames", "pores")
    # the frames up to the last step that finished (a run stopped by an error dumped its last
    # step's pores at that step's start, before its breaks)
    fsteps = [s for s in fracture.frames(prefix)
              if fracture.frame_time(prefix, s) <= st[-1, 0] + 1e-9]
    last = fracture.Frame(prefix, fsteps[-1])
    res = {"case": case, "width": width, "seed": seed, "ranks": np_, "wall_s": wall,
           "inputs": par, "steps": int(len(st)), "time": float(st[-1, 0]),
           "frame_step": fsteps[-1], "frame_time": last.time}
    if failed:
        res["failed"] = failed
    res.update(hrun.log_times(os.path.join(out, "log.lammps")))
    if failed:    # the run stopped before its end-of-run lines: the log's are of its setup
        res.update({k: None for k in ("loop_s", "relax_s", "flow_s", "coupling_solves",
                                      "unconverged_relaxations")})
    res["broken"] = int(len(br))
    res["s_per_broken_beam"] = wall / len(br) if len(br) else float("nan")
    res["pattern"] = fracture.pattern(last, br, c)
    res["pore_pressure_range"] = [float(last.pores[:, 2].min()), float(last.pores[:, 2].max())]
    res["history"] = [fracture.pattern(fracture.Frame(prefix, s), br, c) for s in fsteps]
    res["pressures"] = fracture.pressures(st)
    eff = fracture.efficiency(st, store=math.pi * RW * RW)
    res["efficiency"] = {"final": eff["efficiency"][-1], "fracture": eff["fracture"][-1],
                         "leaked": eff["leaked"][-1], "wellbore": eff["wellbore"][-1],
                         "injected": eff["injected"][-1]}
    res["wellbore_pressure"] = {"time": st[:, 0].tolist(), "p": st[:, 1].tolist(),
                                "broken": st[:, 5].astype(int).tolist()}
    warning = sealed_well(res)
    if warning:
        res["warning"] = warning
    write_json(os.path.join(out, "result.json"), res)
    return res


def pictures(out, res, movie=False):
    """pattern.png (fractures by aperture and by pressure at the last frame), history.png
    (wellbore pressure and broken beams against time), one png per
    frame and an mp4 of them, and VTK files of the last frame."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    w = res["width"]
    xy, r, bonds = fracture.read_data(os.path.join(out, "well.data"))
    prefix = os.path.join(out, "frames", "pores")
    fsteps = [s for s in fracture.frames(prefix) if s <= res["frame_step"]]
    last = fracture.Frame(prefix, fsteps[-1])
    c = 0.5 * w

    def frame_axes(ax, fr, colour):
        lc = fracture.draw(fr, xy, ax, colour=colour, cmap="viridis" if colour == "aperture" else "plasma")
        ax.add_patch(plt.Circle((c, c), RW, color="k"))
        ax.set_xlim(0, w)
        ax.set_ylim(0, w)
        ax.set_aspect("equal")
        return lc

    fig, ax = plt.subplots(1, 2, figsize=(11, 5))
    lc = frame_axes(ax[0], last, "aperture")
    fig.colorbar(lc, ax=ax[0], label="aperture (bond lengths)")
    ax[0].set_title(f"{res['case']}, seed {res['seed']}: {res['pattern']['broken']} broken beams, "
                    f"t = {last.time:.3g}")
    lc = frame_axes(ax[1], last, "pressure")
    fig.colorbar(lc, ax=ax[1], label="pressure p / E")
    ax[1].set_title("fractures by fluid pressure")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "pattern.png"), dpi=100)
    plt.close(fig)

    wp = res["wellbore_pressure"]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.plot(wp["time"], wp["p"], "b-")
    ax.set_xlabel("time")
    ax.set_ylabel("wellbore pressure p / E", color="b")
    a2 = ax.twinx()
    a2.step(wp["time"], wp["broken"], "r-", where="post")
    a2.set_ylabel("broken beams", color="r")
    ax.set_title(f"breakdown {res['pressures']['breakdown']:.3g}, propagation "
                 f"{res['pressures']['propagation']:.3g}")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "history.png"), dpi=100)
    plt.close(fig)

    os.makedirs(os.path.join(out, "pngs"), exist_ok=True)
    vmax = max(res["pattern"]["max_aperture"], 1e-12)
    pngs = []
    br = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    for s in fsteps:
        fr = fracture.Frame(prefix, s)
        fig, ax = plt.subplots(figsize=(5, 5))
        lc = frame_axes(ax, fr, "aperture")
        lc.set_clim(0.0, vmax)
        ax.set_title(f"t = {fr.time:.3g}, {int((br[:, 0] <= s).sum())} broken beams")
        p = os.path.join(out, "pngs", f"frame_{s:06d}.png")
        fig.savefig(p, dpi=80)
        plt.close(fig)
        pngs.append(p)
    fracture.export(out, pngs, last, xy, r, bonds, movie)


def summary(results):
    """Mean and sd over seeds of each case's figures."""
    rows = {}
    for r in results:
        rows.setdefault(r["case"], []).append(r)
    keys = [("broken", lambda r: r["broken"]), ("length", lambda r: r["pattern"]["length"]),
            ("radius", lambda r: r["pattern"]["radius"]), ("tips", lambda r: r["pattern"]["tips"]),
            ("branch_points", lambda r: r["pattern"]["branch_points"]),
            ("branches", lambda r: r["pattern"]["branches"]),
            ("arms", lambda r: r["pattern"]["arms_at_half_radius"]),
            ("box_dimension", lambda r: r["pattern"]["box_dimension"]),
            ("stimulated_area", lambda r: r["pattern"]["stimulated_area"]),
            ("max_aperture", lambda r: r["pattern"]["max_aperture"]),
            ("breakdown", lambda r: r["pressures"]["breakdown"]),
            ("propagation", lambda r: r["pressures"]["propagation"]),
            ("efficiency", lambda r: r["efficiency"]["final"]),
            ("time", lambda r: r["time"]), ("wall_s", lambda r: r["wall_s"]),
            ("s_per_broken_beam", lambda r: r["s_per_broken_beam"])]
    out = {}
    for case, all_rs in rows.items():
        rs = [r for r in all_rs if "failed" not in r]
        out[case] = {"seeds": [r["seed"] for r in rs],
                     "failed": {str(r["seed"]): r["failed"] for r in all_rs if "failed" in r},
                     "K_m": rs[0]["inputs"]["K_m"] if rs else float("nan")}
        if not rs:
            continue
        for k, f in keys:
            v = np.array([f(r) for r in rs], dtype=float)
            with warnings.catch_warnings():    # a measure undefined on every run: nan
                warnings.simplefilter("ignore", RuntimeWarning)
                mean, sd = float(np.nanmean(v)), float(np.nanstd(v))
            out[case][k] = {"mean": mean, "sd": sd, "values": v.tolist()}
    return out


def markdown(summ):
    cols = ["broken", "radius", "length", "tips", "branch_points", "arms", "box_dimension",
            "stimulated_area", "max_aperture", "breakdown", "propagation", "efficiency", "time",
            "wall_s"]
    lines = ["| case | K_m | " + " | ".join(cols) + " |", "|---|---|" + "---|" * len(cols)]
    notes = []
    for case, s in summ.items():
        if s["seeds"]:
            lines.append(f"| {case} ({len(s['seeds'])} seeds) | {s['K_m']:.2f} | " + " | ".join(
                f"{s[c]['mean']:.3g} ± {s[c]['sd']:.2g}" for c in cols) + " |")
        for seed, msg in s["failed"].items():
            notes.append(f"- {case}, packing seed {seed}: stopped: {msg}")
    return "\n".join(lines + [""] + notes) + "\n"


def run_name(scheme, case):
    """The case's name in results and folders (OUT/NAME_sSEED): the scheme's prefixed but
    the coupled one's."""
    return case if scheme == "coupled" else f"{scheme}_{case}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=["high"], choices=["high", "half", "lowvisc"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1])
    ap.add_argument("--width", type=float, default=100.0)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--dt", type=float, default=0.5)
    ap.add_argument("--np", type=int, default=1)
    ap.add_argument("--Km", type=float, default=K_M_HIGH,
                    help=f"K_m of the high case (default {K_M_HIGH}); the others follow from it")
    ap.add_argument("--matrix", default="no", choices=["yes", "no"])
    ap.add_argument("--pot", default="huang2013", choices=sorted(crack.LATTICES),
                    help="parameter set in potentials/ (default huang2013; the rates, K_m and the "
                         "physical equivalent follow its lattice's E' and K_Ic)")
    ap.add_argument("--hold", default=None,
                    help='loose pieces: free (held, without contacts; the default of the coupled '
                         'scheme), hold (the paper\'s scheme\'s) or "tether K" (fix hfrac/relax '
                         'loose; README: A decade either side of K_m)')
    ap.add_argument("--loose", default=None, choices=["wall", "open"],
                    help="broken throats at loose pieces: open (they conduct at the smaller "
                         "disc's radius; the default of the coupled scheme) or wall (their "
                         "geometric aperture; the paper's scheme's); fix hfrac/flow loose, "
                         "README: A decade either side of K_m")
    ap.add_argument("--monolithic", default="rescue", choices=["no", "rescue", "yes"],
                    help="fix hfrac/flow monolithic (default rescue)")
    ap.add_argument("--scheme", default="coupled", choices=sorted(SCHEMES),
                    help="coupled (default) or the paper's staggered scheme (README)")
    ap.add_argument("--tol", type=float, default=1e-8,
                    help="fix hfrac/relax tol (default 1e-8; README: Error against run time)")
    ap.add_argument("--couple-tol", type=float, default=1e-6,
                    help="fix hfrac/flow couple tol (default 1e-6; README: Error against run time)")
    ap.add_argument("--against", default=None,
                    help="a directory of runs of the same cases and seeds (another --out): each "
                         "run's result.json gets its differences from that run (hfrac.fracture."
                         "against) under 'against', printed too")
    ap.add_argument("--movie", action="store_true", help="write growth.mp4 (needs ffmpeg)")
    ap.add_argument("--progress", action="store_true")
    ap.add_argument("--out", default=os.path.join(os.getcwd(), "vertical_well"))
    ap.add_argument("--summary", action="store_true",
                    help="only gather OUT/*/result.json into OUT/summary.json and summary.md")
    a = ap.parse_args(argv)
    if not (math.isfinite(a.Km) and a.Km > 0.0):
        ap.error(f"--Km must be a positive number, not {a.Km}")
    if a.hold and not re.fullmatch(r"free|hold|tether\s+[0-9.eE+-]+", a.hold.strip()):
        ap.error(f'--hold must be free, hold or "tether K", not {a.hold!r}')
    if a.steps < 1 or a.np < 1 or min(a.seeds) < 1 or not a.dt > 0.0 or not a.width > 2.0 * RW:
        ap.error(f"--steps, --np and --seeds must be at least 1, --dt positive, --width above "
                 f"the well's diameter {2.0 * RW:g}")
    if a.against and not a.summary:
        # checked before the runs, not after them
        for case in a.cases:
            name = run_name(a.scheme, case)
            for seed in a.seeds:
                ref = os.path.join(a.against, f"{name}_s{seed}")
                missing = [f for f in ("breaks.txt", "steps.txt", "result.json")
                           if not os.path.exists(os.path.join(ref, f))]
                if missing:
                    ap.error(f"--against: {ref} has no {', '.join(missing)} (a run of "
                             f"{name}, packing seed {seed}, with --out {a.against})")
    # the scheme's settings, then the options that replace them (--hold and --loose: a
    # keyword given twice to dict() was a TypeError, so that neither option could be used)
    extra = {"tol": a.tol, "couple": f"{a.couple_tol:g} 100", **SCHEMES[a.scheme], "pot": a.pot,
             "mono": a.monolithic}
    if a.hold:
        extra["hold"] = a.hold
    if a.loose:
        extra["loose"] = a.loose
    results = []
    if a.summary:
        for d in sorted(os.listdir(a.out)):
            f = os.path.join(a.out, d, "result.json")
            if os.path.exists(f):
                with open(f) as fj:
                    results.append(json.load(fj))
    for case in ([] if a.summary else a.cases):
        name = run_name(a.scheme, case)
        for seed in a.seeds:
            out = os.path.join(os.path.abspath(a.out), f"{name}_s{seed}")
            print(f"{name}, packing seed {seed}, {a.width:g} x {a.width:g}: {out}", flush=True)
            t0 = time.perf_counter()
            failed = None
            try:
                wall, par = run_case(out, case, a.width, seed, a.np, a.steps, a.dt, a.progress,
                                     a.matrix,
                                     extra=extra,
                                     K_m_high=a.Km)
            except RuntimeError as e:
                # a run that stops with an error is reported, with its message, and the others
                # go on; its last frame is measured and drawn (the means of summary leave it out)
                failed = hrun.error_line(str(e))
                wall, par = time.perf_counter() - t0, inputs(a.width, case, a.Km, a.pot)
                print(f"  stopped: {failed}", flush=True)
                if not fracture.frames(os.path.join(out, "frames", "pores")):
                    res = {"case": name, "seed": seed, "width": a.width, "failed": failed}
                    write_json(os.path.join(out, "result.json"), res)
                    results.append(res)
                    continue
            res = analyse(out, name, a.width, seed, wall, par, a.np, failed)
            if a.against:
                res["against"] = fracture.against(out, os.path.join(a.against, f"{name}_s{seed}"))
                write_json(os.path.join(out, "result.json"), res)
                print(f"  against {a.against}: {res['against']}", flush=True)
            pictures(out, res, a.movie)
            p = res["pattern"]
            print(f"  {res['broken']} broken beams in {wall:.0f} s ({res['s_per_broken_beam']:.2f} s "
                  f"each), radius {p['radius']:.1f}, {p['tips']} tips, {p['branch_points']} branch "
                  f"points, D = {p['box_dimension']:.2f}, breakdown pressure "
                  f"{res['pressures']['breakdown']:.3g}; pictures in {out}", flush=True)
            if res.get("warning"):
                print(f"  warning: {res['warning']}", flush=True)
            results.append(res)
    summ = summary(results)
    os.makedirs(a.out, exist_ok=True)
    write_json(os.path.join(a.out, "summary.json"), summ)
    with open(os.path.join(a.out, "summary.md"), "w") as f:
        f.write(markdown(summ))
    print(markdown(summ))


if __name__ == "__main__":
    main()
