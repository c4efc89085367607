#!/usr/bin/env python3
"""Hydraulic fracturing from a perforated horizontal wellbore (section 4.2 of the paper, Figs.
8-9): runs in.horizontal on the upper half of the domain (the mirror line through the
wellbore's axis), measures each perforation's crack and draws the stages.

  ./hfrac python examples/horizontal_well/horizontal.py --seeds 1 --out OUT [--movie] [--progress]

Writes OUT/sSEED/ (the run's files, result.json, stages.png, history.png, pngs/, growth.mp4
with ffmpeg, vtk/) and prints per perforation when its crack started and how far it grew.
"""
import argparse
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "vertical_well"))
import vertical  # noqa: E402

from hfrac import fracture, packing, run as hrun  # noqa: E402
from hfrac.network import write_data  # noqa: E402
from hfrac.units import Scales  # noqa: E402

INPUT = os.path.join(HERE, "in.horizontal")
# the paper's section 4.2: lambda 1e-10, a fluid of 0.8 Pa s in rock of k0 1e-19 m^2, the
# vertical stress 80 MPa and the horizontal one half of it; E0 = 60 GPa (granite) makes the
# vertical stress 80 MPa / (60 GPa / 1.279) = 1.7e-3 of the lattice's stress unit
ROCK = {"E0": 60e9, "ct": 1e-9, "k0": 1e-19, "mu": 0.8}
LAMBDA = 1e-10
S_V_PA = 80e6
# the sample (upper half): W x H, the stage from X0 to X1, the half wellbore's height RW (its
# storage only: the cased wellbore is intact rock in the packing), six perforations of width 1
# from the axis to HP above it, the mirror line held in x at XA
W, H = 100.0, 50.0
X0, X1, RW, HP = 20.0, 80.0, 1.5, 5.5
XA = 10.0
PERFS = [25.0, 35.0, 45.0, 55.0, 65.0, 75.0]
# the rate for K_m = 1 (per wing: each perforation's crack is one wing of a KGD, fed by a sixth
# of the rate) with the M vertex of one such crack reaching 0.7 H at T_REACH; at K_m 0.5 (the
# default before) several cracks start together and the wellbore pressure rises to 4 times the
# vertical stress, breaking up the rock along the axis (README.md)
K_M = 1.0
# the beams (potentials/POT.hfrac) and their lattice's E', nu and K_Ic (examples/crack)
POT = "huang2013"
LATTICES = vertical.crack.LATTICES
# a crack has grown once it stands this far above its perforation's tip (two bond lengths)
GREW = 2.0
# the run stops once the cracks the wellbore feeds, or a beam off them, reach this far above the
# axis (in.horizontal's two stop rules)
YSTOP = 0.7 * H
T_REACH = 15.0 * math.sqrt(2.0)    # 21.2 (written before as a half-length of 1.4 H at t = 60)


def inputs(K_m=K_M, E0=ROCK["E0"], pot=POT):
    E, K_Ic = LATTICES[pot]["E"], LATTICES[pot]["K_Ic"]
    stress = E0 / E
    fstore = 1.0 / (ROCK["ct"] * stress)
    Kp = 4.0 * math.sqrt(2.0 / math.pi) * K_Ic
    P = (Kp / K_m) ** 4 / E ** 3                 # mu' Q of one perforation's crack
    L = 0.7 * H                                   # a KGD's half-length: the crack above the axis
    Q1 = vertical.crack.m_vertex_rate(L, T_REACH, E, P)
    mu_p = P / Q1
    km = mu_p * LAMBDA / (12.0 * fstore)
    Q = len(PERFS) * Q1 / 2.0                     # the half model takes half of the stage's rate
    Lstar = math.sqrt(ROCK["k0"] / km)
    s = Scales.for_lambda(LAMBDA, ROCK["k0"], ROCK["mu"], E0, Lstar, ROCK["ct"], E)
    syy = S_V_PA / stress
    phys = {"E0_Pa": E0, "ct_per_Pa": ROCK["ct"], "k0_m2": ROCK["k0"], "mu_Pa_s": ROCK["mu"],
            "length_unit_m": Lstar, "time_unit_s": s.t, "stress_unit_Pa": stress,
            "stage_rate_m2_per_s": s.rate_si(2 * Q * fstore), "vertical_stress_Pa": S_V_PA,
            "horizontal_stress_Pa": 0.5 * S_V_PA,
            "K_Ic_Pa_sqrt_m": K_Ic * stress * math.sqrt(Lstar)}
    return {"q": Q * fstore, "lam": LAMBDA, "km": km, "fstore": fstore, "mu_prime": mu_p,
            "K_m_per_crack": K_m, "syy": syy, "sxx": 0.5 * syy, "pot": pot, "physical": phys}


def surround_stiffness(pot=POT):
    """fix hfrac/confine surround for this sample: 2 G / R, the Lame stiffness of an infinite
    plane of the lattice's shear modulus G around a hole of the sample's area (radius R)."""
    G = LATTICES[pot]["E"] / (2.0 * (1.0 + LATTICES[pot]["nu"]))
    return 2.0 * G / math.sqrt(W * H / math.pi)


def wellbore_area():
    return (X1 - X0) * RW + len(PERFS) * 1.0 * (HP - RW)


def run(out, seed, np_=1, steps=400, dt=0.5, progress=False, K_m=K_M, surround=None,
        loose="open", hold="free", E0=ROCK["E0"], matrix="no", pot=POT, mono="rescue"):
    """Runs in.horizontal in out; surround None: the rock around the sample
    (surround_stiffness()), 0: the tractions alone."""
    surround = surround_stiffness(pot) if surround is None else surround
    os.makedirs(os.path.join(out, "frames"), exist_ok=True)
    data = os.path.join(out, "hwell.data")
    if not os.path.exists(data):
        holes = [("rect", x - 0.5, -1.0, x + 0.5, HP) for x in PERFS]
        net = packing.pack(W, H, seed=seed, holes=holes)
        write_data(data, net)
        packing.write_triangles(data + ".triangles", net)
    par = inputs(K_m, E0, pot)
    par["surround"] = surround
    par["loose"] = loose
    par["hold"] = hold
    par["matrix"] = matrix
    par["monolithic"] = mono
    v = {"data": "hwell.data", "width": W, "height": H, "x0": X0, "x1": X1, "hp": HP, "xa": XA,
         "q": par["q"], "wstore": wellbore_area(), "lam": par["lam"], "km": par["km"],
         "aperture": vertical.APERTURE, "fstore": par["fstore"], "sxx": par["sxx"],
         "syy": par["syy"], "pw0": par["sxx"], "dt": dt, "steps": steps, "ystop": YSTOP,
         # a run shorter than the dump interval would end without a frame to measure
         "seed": seed, "dump": min(10, steps), "surround": surround, "loose": loose,
         "hold": hold, "matrix": matrix, "pot": pot, "mono": mono}
    v.update({f"p{k + 1}": x for k, x in enumerate(PERFS)})
    for f in ("breaks.txt", "steps.txt"):
        if os.path.exists(os.path.join(out, f)):
            os.remove(os.path.join(out, f))
    seen = [0, time.perf_counter()]
    watch = (lambda: vertical.progress_lines(os.path.join(out, "steps.txt"), seen, YSTOP,
                                             "top of the fed cracks")) if progress else None
    return hrun.run_input(out, INPUT, v, np_, watch), par


def cracks(br, st, last):
    """Per perforation, its crack as it grew: a broken beam joins the crack of an earlier one
    whose throat shares a pore with its own (the fracture's connectivity on the flow lattice,
    the wellbore's node left out), the nearest perforation's when its throat opens onto the
    wellbore; one joined to neither waits until a crack reaches it. Per crack: the time it
    started, its height above the perforation against time, its final height and lateral drift
    (the x of its highest break less the perforation's: positive towards larger x), whether it
    still grew over the last quarter of the run, when it first stood GREW above its perforation
    (`grew`: the time and the wellbore pressure then), and the cracks it met (`meets`: the other
    perforation, the time the two first shared a pore and that pore's height). Returns them and
    the count of beams on no crack. (Nearest in x, as before, mixed two cracks where one
    drifted past the midline between their perforations.)"""
    t_of_step = dict(zip(range(1, len(st) + 1), st[:, 0]))
    npores = len(last.pores)
    pores_of = {}
    for row in last.broken():
        key = (int(min(row[0], row[1])), int(max(row[0], row[1])))
        pores_of[key] = [int(n) for n in row[2:4] if n >= 0]
    owner = np.full(len(br), -1)
    joined = np.zeros(len(br), dtype=int)    # the step a beam joined its crack
    at_pore = {}                             # pore -> the crack that reached it first
    meets = [dict() for _ in PERFS]

    def join(i, k, step):
        owner[i], joined[i] = k, step
        for n in pores(i):
            if n >= npores:
                continue
            o = at_pore.setdefault(n, k)
            if o != k:
                meets[k].setdefault(o, (step, n))
                meets[o].setdefault(k, (step, n))

    def pores(i):
        return pores_of.get((int(min(br[i, 1], br[i, 2])), int(max(br[i, 1], br[i, 2]))), [])

    waiting = []
    steps_ = sorted(set(br[:, 0].astype(int))) if len(br) else []
    for step in steps_:
        waiting += list(np.flatnonzero(br[:, 0] == step))
        grew = True
        while grew:    # a beam that joins may reach others that wait
            grew = False
            for i in list(waiting):
                ns = pores(i)
                ks = [at_pore[n] for n in ns if n < npores and n in at_pore]
                if ks:
                    k = ks[0]
                elif any(n >= npores for n in ns):    # a wall of the wellbore: a perforation's
                    k = int(np.argmin(np.abs(np.array(PERFS) - br[i, 4])))
                else:
                    continue
                join(i, k, step)
                waiting.remove(i)
                grew = True
    out = []
    tq = st[int(0.75 * len(st)), 0] if len(st) else 0.0
    for k, x in enumerate(PERFS):
        mine = np.flatnonzero(owner == k)
        if not len(mine):
            out.append({"x": x, "started": None, "height": 0.0, "drift": 0.0, "growing": False,
                        "grew": None, "meets": [], "history": []})
            continue
        hist, top = [], 0.0
        for s_ in range(1, len(st) + 1):
            here = mine[joined[mine] <= s_]
            top = float(br[here, 5].max() - HP) if len(here) else 0.0
            hist.append([float(t_of_step[s_]), max(top, 0.0)])
        i = mine[int(np.argmax(br[mine, 5]))]
        late = [h for t, h in hist if t >= tq]
        up = [q for q, (t, h_) in enumerate(hist) if h_ > GREW]
        out.append({"x": x, "started": float(t_of_step.get(int(joined[mine].min()), 0.0)),
                    "height": max(top, 0.0), "drift": float(br[i, 4] - x),
                    "growing": bool(late and late[-1] > late[0] + 0.5),
                    "grew": [hist[up[0]][0], float(st[up[0], 1])] if up else None,
                    "meets": [[PERFS[o], float(t_of_step.get(s_, 0.0)),
                               float(last.pores[n, 1])]
                              for o, (s_, n) in sorted(meets[k].items(), key=lambda e: e[1])],
                    "history": hist})
    return out, int(np.sum(owner < 0))


def ended(st, stopped=None):
    """Which of in.horizontal's rules ended the run, from its last row of steps.txt (column 8:
    the top of the fed cracks, 9: of the other broken beams): a key of ENDS."""
    if stopped:
        return "error"
    if st[-1, 7] > YSTOP:
        return "stop height"
    return "off the cracks" if st[-1, 8] > YSTOP else "steps"


def analyse(out, seed, wall, par, stopped=None):
    br = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    st = st[st[:, 0] > 0]
    prefix = os.path.join(out, "frames", "pores")
    last = fracture.Frame(prefix, fracture.frames(prefix)[-1])
    res = {"seed": seed, "wall_s": wall, "inputs": par, "steps": int(len(st)), "stopped": stopped,
           "ended": ended(st, stopped), "time": float(st[-1, 0]), "broken": int(len(br))}
    res.update(hrun.log_times(os.path.join(out, "log.lammps")))
    res["s_per_broken_beam"] = wall / len(br) if len(br) else float("nan")
    res["pattern"] = fracture.pattern(last, br, (0.5 * (X0 + X1), 0.0))
    res["pressures"] = fracture.pressures(st)
    eff = fracture.efficiency(st, store=wellbore_area(), p0=par["sxx"])    # it starts at sxx
    res["efficiency"] = eff["efficiency"][-1]
    res["cracks"], res["beams_off_the_cracks"] = cracks(br, st, last)
    res["order"] = [c["x"] for c in sorted((c for c in res["cracks"] if c["started"] is not None),
                                           key=lambda c: c["started"])]
    res["wellbore_pressure"] = {"time": st[:, 0].tolist(), "p": st[:, 1].tolist(),
                                "broken": st[:, 5].astype(int).tolist()}
    vertical.write_json(os.path.join(out, "result.json"), res)
    return res


def draw_wellbore(ax):
    """The stage on the axis and its perforations."""
    from matplotlib.patches import Rectangle
    ax.plot([X0, X1], [0.0, 0.0], "k-", lw=4)
    for x in PERFS:
        ax.add_patch(Rectangle((x - 0.5, 0.0), 1.0, HP, color="k"))


def pictures(out, res, movie=False):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    xy, r, bonds = fracture.read_data(os.path.join(out, "hwell.data"))
    prefix = os.path.join(out, "frames", "pores")
    steps = fracture.frames(prefix)
    # the stages from the first dump with a broken throat (before it a frame has nothing to
    # colour: at K_m 2 the first crack starts at t = 28 of 61)
    cracked = [s for s in steps if len(fracture.Frame(prefix, s).broken())] or steps
    picks = sorted({cracked[int(round(f * (len(cracked) - 1)))] for f in (0.25, 0.5, 0.75, 1.0)})
    fig, axs = plt.subplots(len(picks), 1, figsize=(9, 2.6 * len(picks)))
    axs = np.atleast_1d(axs)
    for ax, s in zip(axs, picks):
        fr = fracture.Frame(prefix, s)
        lc = fracture.draw(fr, xy, ax, colour="pressure", cmap="plasma")
        draw_wellbore(ax)
        ax.set_xlim(0, W)
        ax.set_ylim(0, H)
        ax.set_aspect("equal")
        ax.set_title(f"t = {fr.time:.3g}")
        fig.colorbar(lc, ax=ax, label="p / E")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "stages.png"), dpi=90)
    plt.close(fig)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    wp = res["wellbore_pressure"]
    ax[0].plot(wp["time"], wp["p"], "b-")
    ax[0].set_xlabel("time")
    ax[0].set_ylabel("wellbore pressure p / E")
    for c in res["cracks"]:
        if c["history"]:
            h = np.array(c["history"])
            ax[1].plot(h[:, 0], h[:, 1], label=f"x = {c['x']:g}")
    ax[1].set_xlabel("time")
    ax[1].set_ylabel("crack height above its perforation")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "history.png"), dpi=90)
    plt.close(fig)
    os.makedirs(os.path.join(out, "pngs"), exist_ok=True)
    pngs = []
    for s in steps:
        fr = fracture.Frame(prefix, s)
        fig, ax = plt.subplots(figsize=(8, 4.4))
        lc = fracture.draw(fr, xy, ax, colour="pressure", cmap="plasma")
        lc.set_clim(0.0, max(res["pressures"]["max"], 1e-12))
        draw_wellbore(ax)
        ax.set_xlim(0, W)
        ax.set_ylim(0, H)
        ax.set_aspect("equal")
        ax.set_title(f"t = {fr.time:.3g}")
        p = os.path.join(out, "pngs", f"frame_{s:06d}.png")
        fig.savefig(p, dpi=70)
        plt.close(fig)
        pngs.append(p)
    fracture.export(out, pngs, fracture.Frame(prefix, steps[-1]), xy, r, bonds, movie)


ENDS = {"error": "an error", "stop height": "the fed cracks at the stop height",
        "off the cracks": "a beam off the fed cracks broke above the stop height",
        "steps": "the step limit"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--np", type=int, default=1)
    ap.add_argument("--Km", type=float, default=K_M, help=f"K_m of each crack (default {K_M})")
    ap.add_argument("--E0", type=float, default=ROCK["E0"] / 1e9,
                    help="the rock's Young's modulus in GPa (default %(default)g): it sets the "
                         "stresses of the paper's 80 MPa in the lattice's unit")
    ap.add_argument("--surround", default="auto",
                    help="fix hfrac/confine surround: a stiffness, or 'auto' for 2G/R, the rock "
                         "around the sample (default; 0: the tractions alone)")
    ap.add_argument("--loose", default="open", choices=["wall", "open"],
                    help="fix hfrac/flow loose (default open: their throats stay open)")
    ap.add_argument("--monolithic", default="rescue", choices=["no", "rescue", "yes"],
                    help="fix hfrac/flow monolithic (default rescue)")
    ap.add_argument("--hold", default="free",
                    help='loose pieces: free (default: held, without contacts), hold or '
                         '"tether K" (fix hfrac/relax loose)')
    ap.add_argument("--pot", default=POT, choices=sorted(LATTICES),
                    help="the beams, potentials/POT.hfrac (default %(default)s); the rate, K_m "
                         "and the stresses in the lattice's unit follow its E' and K_Ic")
    ap.add_argument("--matrix", default="no", choices=["yes", "no"],
                    help="fix hfrac/flow matrix: flow through the intact rock (default no)")
    ap.add_argument("--movie", action="store_true")
    ap.add_argument("--progress", action="store_true")
    ap.add_argument("--out", default=os.path.join(os.getcwd(), "horizontal_well"))
    a = ap.parse_args(argv)
    if a.steps < 1 or a.np < 1:
        ap.error("--steps and --np must be at least 1")
    for name in ("Km", "E0"):
        if not (math.isfinite(getattr(a, name)) and getattr(a, name) > 0.0):
            ap.error(f"--{name} must be a positive number, not {getattr(a, name)}")
    try:
        surround = surround_stiffness(a.pot) if a.surround == "auto" else float(a.surround)
    except ValueError:
        ap.error(f"--surround must be a stiffness or auto, not {a.surround}")
    if not (math.isfinite(surround) and surround >= 0.0):
        ap.error(f"--surround must be a stiffness >= 0 or auto, not {a.surround}")
    for seed in a.seeds:
        out = os.path.join(os.path.abspath(a.out), f"s{seed}")
        print(f"packing seed {seed}, {W:g} x {H:g} (upper half): {out}", flush=True)
        stopped = None
        t0 = time.perf_counter()
        try:
            wall, par = run(out, seed, a.np, a.steps, progress=a.progress, K_m=a.Km,
                            surround=surround, loose=a.loose, hold=a.hold, E0=a.E0 * 1e9,
                            matrix=a.matrix, pot=a.pot, mono=a.monolithic)
        except RuntimeError as e:
            # measured up to where it stopped, with the message in result.json
            stopped = hrun.error_line(str(e))
            wall = time.perf_counter() - t0
            par = dict(inputs(a.Km, a.E0 * 1e9, a.pot), surround=surround, loose=a.loose, hold=a.hold,
                       matrix=a.matrix, monolithic=a.monolithic)
            print(f"  stopped: {stopped}", flush=True)
            if not (os.path.exists(os.path.join(out, "steps.txt")) and
                    fracture.frames(os.path.join(out, "frames", "pores"))):
                continue    # stopped before its first step or frame: nothing to measure
        res = analyse(out, seed, wall, par, stopped)
        pictures(out, res, a.movie)
        print(f"  {res['broken']} broken beams in {wall:.0f} s, ended at t = {res['time']:g} ("
              f"{ENDS[res['ended']]}); cracks started in the order of x = {res['order']}",
              flush=True)
        for c in res["cracks"]:
            print(f"  perforation x = {c['x']:4.0f}: started at t = {c['started']}, height "
                  f"{c['height']:.1f}, drift {c['drift']:+.1f}, "
                  f"{'still growing' if c['growing'] else 'stopped'}"
                  + "".join(f", meets x = {m[0]:g} at t = {m[1]:g}, y = {m[2]:.1f}"
                            for m in c["meets"]),
                  flush=True)


if __name__ == "__main__":
    main()
