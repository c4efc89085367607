#!/usr/bin/env python3
"""A straight crack pressurised by fluid, against the plane-strain solutions (issue 11; see
README.md). Every case builds a square packing, removes the bonds that cross the crack (a
segment of half-length a along y = centre), feeds fluid into the crack's centre pore through
fix hfrac/flow (examples/crack/in.crack) and compares with ../../shared/REFERENCE.md.

  sneddon     unbreakable beams, one volume of fluid: the opening profile, the volume and the
              pressure force on the faces against Sneddon's crack at the measured pressure.
  toughness   the paper's breakable beams (potentials/huang2013.hfrac) on cracks of several
              half-lengths: the pressure at which the first beam reaches eq. 3's limit, from the
              linear response at one pressure (every beam's eq. 3 is a quadratic in the
              pressure), and K_Ic = p_c sqrt(pi a).

  ./hfrac python examples/crack/crack.py sneddon --a 12 --width 240 --out OUT
  ./hfrac python examples/crack/crack.py toughness --a 4 6 8 12 --seeds 1 2 3 --out OUT

Each writes OUT/crack.json (keys in README.md) and, for sneddon, OUT/opening.png.
"""
import argparse
import json
import math
import os
import re
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(TOP, "python"))
from hfrac import run as hrun  # noqa: E402
from hfrac.network import write_data  # noqa: E402
from hfrac.packing import pack, write_triangles  # noqa: E402

IN_CRACK = os.path.join(HERE, "in.crack")
# the lattice's in-plane Young's modulus with the paper's beam constants (Phi 0): uniaxial
# tension, 5 seeds, 1.279 +- 0.014 (examples/uniaxial/README.md); E' of the 2D lattice
E_LATTICE = 1.279
NU_LATTICE = 0.237    # its Poisson ratio (the same tests)
UNBREAKABLE = "kn 1.0 0.1 ratio 0.2 epsc 0.5 0 phic 0.5 0 Phi 0.0 seed {seed}"
# K_Ic of the guided path (case toughness --guided, README.md)
K_IC_GUIDED = 4.5e-3
K_IC_UNIFORM = 4.4e-3    # the same with --uniform
K_IC_TENSION = 6.4e-3    # the same with --tension (12 cracks: 6.4e-3 +- 0.8e-3)
# per parameter set of potentials/: the lattice's E' and nu (examples/uniaxial) and K_Ic (the
# guided path for huang2013; any beam, a = 6-12, 9 cracks, for huang2013_calibrated, whose K_Ic
# falls by 19 % from a = 6 to 12: README.md), for the scenes that set their rates from them
LATTICES = {"huang2013": {"E": E_LATTICE, "nu": NU_LATTICE, "K_Ic": K_IC_GUIDED},
            "huang2013_calibrated": {"E": 1.6, "nu": 0.25, "K_Ic": 7.95e-3}}
HUANG2013 = "kn 1.0 0.1 ratio 0.2 epsc 0.003 0.0003 phic 0.005 0.0005 Phi 0.0 seed {seed}"
# a path of beams with the mean thresholds and no spread (the lattice's geometry alone varies)
UNIFORM_PATH = "kn 1.0 0.1 ratio 0.2 epsc 0.003 0 phic 0.005 0 Phi 0.0 seed {seed}"


def path_coeff(seed, uniform, tension=False):
    """The path's beams: the paper's, without spread (uniform), or breaking in tension alone
    (tension: eq. 3 without its rotation term, phi_c 1e3; README.md, KGD)."""
    c = UNIFORM_PATH if uniform else HUANG2013
    if tension:
        c = re.sub(r"phic \S+ \S+", "phic 1000 0", c)
    return c.format(seed=seed)


def use_potential(name):
    """toughness --pot: the breakable beams of potentials/NAME.hfrac, and unbreakable ones of
    its k_n and k_s/k_n (the probe is linear, so E_LATTICE only scales the probe's pressure)."""
    from hfrac.calibrate import Params
    global HUANG2013, UNBREAKABLE
    p = Params.read(os.path.join(TOP, "potentials", name + ".hfrac"))
    def coeff(q):
        return q.bond_coeff().split("bond_coeff * ", 1)[1].replace("${seed}", "{seed}")
    HUANG2013 = coeff(p)
    UNBREAKABLE = coeff(p.copy(epsc=0.5, phic=0.5, cv=(p.cv[0], 0.0, 0.0)))


def cracked_packing(wd, width, a, seed, guided=False):
    """A width x width packing (seed) without the bonds that cross y = width/2 within a of the
    centre; guided: the other bonds that cross that line are of type 2 (the crack's path), all
    others of type 1. Returns the data file, the cut bonds (atom IDs i below, j above, crossing
    x - xc), the reference positions, the mean bond length and the other bonds that cross the
    line (as the cut bonds: the crack's path beyond the cut)."""
    net = pack(width, width, seed=seed)
    c = 0.5 * width
    xy, b = net.xy, net.bonds
    y1, y2 = xy[b[:, 0], 1] - c, xy[b[:, 1], 1] - c
    crosses = y1 * y2 < 0
    xs = np.where(crosses, xy[b[:, 0], 0] + (0 - y1) * (xy[b[:, 1], 0] - xy[b[:, 0], 0]) /
                  np.where(crosses, y2 - y1, 1.0), np.inf) - c
    cut = crosses & (np.abs(xs) < a)
    cuts, path = [], []
    for k in np.flatnonzero(crosses):
        i, j = b[k]
        if xy[i, 1] > xy[j, 1]:
            i, j = j, i
        (cuts if cut[k] else path).append((i + 1, j + 1, xs[k]))
    lengths = np.linalg.norm(xy[b[:, 1]] - xy[b[:, 0]], axis=1)
    types = np.where(crosses & guided, 2, 1)[~cut]
    net.bonds = b[~cut]
    data = os.path.join(wd, "crack.data")
    write_data(data, net, bond_types=types, n_bond_types=2)
    write_triangles(data + ".triangles", net)
    return data, np.array(cuts), xy, float(lengths.mean()), np.array(path)


def pyplot():
    """matplotlib's pyplot without a display, or None where matplotlib is missing"""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        return plt
    except ImportError:
        return None


def save(plt, fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_lmp(wd, data, width, variables, np_=1):
    """in.crack in wd (on np_ ranks); returns the wall time and the thermo rows by step (step 0
    first)."""
    args = ["-in", IN_CRACK, "-log", "log.lammps", "-var", "data", data,
            "-var", "width", str(width), "-var", "xc", str(0.5 * width),
            "-var", "yc", str(0.5 * width)]
    for k, v in variables.items():
        args += ["-var", k, str(v)]
    p, wall = hrun.lmp(args, wd, np_)
    if p.returncode != 0:
        raise RuntimeError(f"lmp failed in {wd}: {hrun.error_line(p.stdout + p.stderr)}")
    rows = {}
    for block in open(os.path.join(wd, "log.lammps")).read().split("   Step")[1:]:
        for ln in block.splitlines()[1:]:
            w = ln.split()
            if not w or not w[0].isdigit():
                break
            rows[int(w[0])] = [float(v) for v in w]
    return wall, np.array([rows[k] for k in sorted(rows)])


def read_dump(path):
    """rows of a LAMMPS dump (after its ITEM header lines)"""
    lines = open(path).read().splitlines()
    start = max(k for k, ln in enumerate(lines) if ln.startswith("ITEM:")) + 1
    return np.array([[float(v) for v in ln.split()] for ln in lines[start:] if ln.strip()])


def openings(wd, cuts, xy0, dump="final.dump"):
    """per bond of cuts (i below, j above, the crossing x): the crossing x and the jump of the
    normal displacement across the crack, from the discs of a dump"""
    d = read_dump(os.path.join(wd, dump))
    pos = {int(r[0]): r[1:3] for r in d}
    w = []
    for i, j, _ in cuts:
        i, j = int(i), int(j)
        w.append((pos[j][1] - pos[i][1]) - (xy0[j - 1, 1] - xy0[i - 1, 1]))
    return cuts[:, 2], np.array(w), d


def sneddon(a, width, seed, out, force="cell", p_target=1e-3):
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    data, cuts, xy0, bond, _ = cracked_packing(out, width, a, seed)
    dt = 1e6
    # the volume of Sneddon's crack at about p_target, with as much again for the pores' storage
    vol = 2.0 * 2.0 * math.pi * p_target * a * a / E_LATTICE
    wall, rows = run_lmp(out, data, width, {
        "q": vol / dt, "dt": dt, "steps": 0, "force": force, "bc1": UNBREAKABLE.format(seed=seed),
        "bc2": UNBREAKABLE.format(seed=seed)})
    # thermo: step time p injected vfrac broken coupling residual
    p = rows[-1, 2]
    dv = rows[-1, 4] - rows[0, 4]
    xs, w, d = openings(out, cuts, xy0)
    ws = 4.0 * p / E_LATTICE * np.sqrt(np.maximum(a * a - xs ** 2, 0.0))
    w0 = 4.0 * p * a / E_LATTICE
    mid = np.abs(xs) < 0.5 * a
    inner = np.abs(xs) < 0.9 * a
    upper = d[:, 2] > 0.5 * width
    res = {
        "case": "sneddon", "a": a, "width": width, "seed": seed, "force": force,
        "discs": len(d), "cut_bonds": len(cuts), "mean_bond_length": bond,
        "bonds_per_half_length": a / bond, "E": E_LATTICE, "pressure": p,
        "centre_opening_ratio": float(np.mean(w[mid] / ws[mid])),
        "profile_rms_error": float(np.sqrt(np.mean((w[inner] - ws[inner]) ** 2)) / w0),
        "volume_ratio": dv / (2.0 * math.pi * p * a * a / E_LATTICE),
        "face_force_ratio": float(d[upper, 4].sum() / (2.0 * a * p)),
        "force_sum": float(np.hypot(d[:, 3].sum(), d[:, 4].sum()) / (2.0 * a * p)),
        "E_from_volume": 2.0 * math.pi * p * a * a / dv,
        "wall_time_s": wall,
    }
    with open(os.path.join(out, "crack.json"), "w") as f:
        json.dump(res, f, indent=1)
    plt = pyplot()
    if plt:
        o = np.argsort(xs)
        fig, ax = plt.subplots(figsize=(6, 3.5))
        xx = np.linspace(-a, a, 400)
        ax.plot(xx / a, 4 * p / E_LATTICE * np.sqrt(a * a - xx ** 2) / w0, "k-", label="Sneddon")
        ax.plot(xs[o] / a, w[o] / w0, "o", ms=3, label=f"lattice (force {force})")
        ax.set_xlabel("x / a")
        ax.set_ylabel("opening / (4 p a / E')")
        ax.set_title(f"a = {a} ({a / bond:.0f} bond lengths), {width} x {width}, seed {seed}")
        ax.legend()
        save(plt, fig, os.path.join(out, "opening.png"))
    return res


def critical_pressure(bonds, p1):
    """the pressure at which the first beam reaches tau = 1, from the bonds' strains and
    rotations at the pressure p1 (linear response: both scale with p; eq. 3 with tensile
    strain only), and the atom IDs of that beam"""
    eps, phi = np.maximum(bonds[:, 2], 0.0), np.maximum(np.abs(bonds[:, 3]), np.abs(bonds[:, 4]))
    A, B = (eps / bonds[:, 6]) ** 2, phi / bonds[:, 7]
    # A s^2 + B s = 1 for the load factor s = p / p1
    s = np.where(A > 0, (-B + np.sqrt(B * B + 4 * A)) / (2 * np.where(A > 0, A, 1.0)),
                 1.0 / np.maximum(B, 1e-300))
    k = int(np.argmin(s))
    return p1 * s[k], (int(bonds[k, 0]), int(bonds[k, 1]))


def probe_volume(a, p_target=2e-4):
    """about twice the volume of Sneddon's crack at p_target (half of it fills the pores)"""
    return 2.0 * 2.0 * math.pi * p_target * a * a / E_LATTICE


def inject(wd, data, width, seed, vol, guided, force="cell", uniform=False, tension=False):
    """one long step that injects vol into the crack, the paper's breakable beams (only the
    path's if guided; uniform: the path's without spread); returns the wall time and the
    thermo rows"""
    dt = 1e6
    bc = path_coeff(seed, uniform, tension)
    bc1 = UNBREAKABLE.format(seed=seed) if guided else bc
    return run_lmp(wd, data, width, {"q": vol / dt, "dt": dt, "steps": 0, "force": force,
                                     "bc1": bc1, "bc2": bc})


def toughness(lengths, seeds, out, width_over_a=20.0, force="cell", guided=False, uniform=False,
              tension=False):
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    cases = []
    for seed in seeds:
        for a in lengths:
            width = round(width_over_a * a)
            wd = os.path.join(out, f"a{a}_s{seed}")
            os.makedirs(wd, exist_ok=True)
            data, cuts, xy0, bond, _ = cracked_packing(wd, width, a, seed, guided)
            vol = probe_volume(a)
            wall, rows = inject(wd, data, width, seed, vol, guided, force, uniform, tension)
            if rows[-1, 5] > 0:
                raise RuntimeError(f"{wd}: beams broke at the probe pressure; lower p_target")
            p1 = rows[-1, 2]
            bonds = read_dump(os.path.join(wd, "bonds.dump"))[:, 1:]
            pc, beam = critical_pressure(bonds, p1)
            d = read_dump(os.path.join(wd, "final.dump"))
            pos = {int(r[0]): r[1:3] for r in d}
            mid = 0.5 * (np.array(pos[beam[0]]) + np.array(pos[beam[1]])) - 0.5 * width
            cases.append({"a": a, "seed": seed, "width": width, "bonds_per_half_length": a / bond,
                          "p_probe": p1, "p_c": pc, "K_Ic": pc * math.sqrt(math.pi * a),
                          "first_beam": beam, "first_beam_x": float(mid[0]),
                          "first_beam_y": float(mid[1]), "wall_time_s": wall})
            print(f"a {a} seed {seed}: p_c {pc:.4e}, K_Ic {cases[-1]['K_Ic']:.4e} "
                  f"(first beam at x {mid[0]:+.2f}, y {mid[1]:+.2f}), {wall:.1f} s", flush=True)
    kic = np.array([c["K_Ic"] for c in cases])
    per_a = {}
    for a in lengths:
        k = np.array([c["K_Ic"] for c in cases if c["a"] == a])
        per_a[str(a)] = {"mean": float(k.mean()), "sd": float(k.std(ddof=1)) if len(k) > 1 else 0.0}
    # a fit p_c = K / sqrt(pi (a + da)): a tip da beyond the cut (least squares in 1 / p_c^2)
    a_arr = np.array([c["a"] for c in cases], float)
    pc_arr = np.array([c["p_c"] for c in cases])
    slope, icpt = np.polyfit(a_arr, 1.0 / pc_arr ** 2, 1) if len(set(lengths)) > 1 else (0, 0)
    res = {"case": "toughness", "force": force, "guided": guided, "uniform_path": uniform,
           "tension_path": tension,
           "width_over_a": width_over_a,
           "cases": cases,
           "K_Ic_mean": float(kic.mean()), "K_Ic_sd": float(kic.std(ddof=1)) if len(kic) > 1 else 0.0,
           "K_Ic_by_length": per_a,
           "fit_K_Ic": float(math.sqrt(math.pi / slope)) if slope > 0 else None,
           "fit_tip_shift": float(icpt / slope) if slope > 0 else None}
    with open(os.path.join(out, "crack.json"), "w") as f:
        json.dump(res, f, indent=1)
    return res


# the toughness-dominated (K) vertex of the KGD fracture (REFERENCE.md): half-length, inlet
# opening and the uniform net pressure for a total rate Q0 into both wings
def k_vertex(t, E, K, Q0):
    Kp = 4.0 * math.sqrt(2.0 / math.pi) * K
    return (0.932388 * (E * Q0 * t / Kp) ** (2.0 / 3.0),
            0.682784 * (Kp * Kp * Q0 * t / (E * E)) ** (1.0 / 3.0),
            0.183074 * (Kp ** 4 / (E * Q0 * t)) ** (1.0 / 3.0))


# the viscosity-dominated (M) vertex, zero lag (REFERENCE.md): half-length, inlet opening and
# inlet net pressure
def m_vertex(t, E, mu, Q0):
    return (0.6152 * (E * Q0 ** 3 * t ** 4 / mu) ** (1.0 / 6.0),
            1.133 * (mu * Q0 ** 3 * t * t / E) ** (1.0 / 6.0),
            0.545 * (mu * E * E / t) ** (1.0 / 3.0))


def m_vertex_rate(L, t, E, muQ):
    """The rate Q0 at which the M vertex reaches half-length L at time t, for the product
    mu' Q0 (which K_m sets: E'^3 mu' Q0 = (K' / K_m)^4)."""
    return ((L / 0.6152) ** 6 * muQ / (E * t ** 4)) ** 0.25


def wing(tip, xs, gap=1.0):
    """The tip of a wing: from the cut's tip, out through the broken path beams whose crossings
    lie within gap (about a bond length) of the last; a beam broken beyond a wider gap (a
    microcrack ahead of the tip, or one that a confinement broke) is not the fluid's crack."""
    for x in np.sort(xs):
        if x > tip + gap:
            break
        tip = max(tip, x)
    return tip


def kgd_profiles(out, line, xy0, prof, hist, E, s_yy, c):
    """The opening along the crack's line (the jump of the normal displacement across every bond
    that crosses it: the cut and the path) and the net pressure of the fracture's pores (the
    nodes of its broken throats) at the steps of in.crack's prof dumps, which are deleted once
    read. Per profile: the wings' tips and the inlet net pressure p of hist, the inlet opening
    (the mean over |x| < 1) against the vertices' w0, the opening's rms difference over the
    inner 0.9 of the crack from Sneddon's ellipse for the lattice's own tips and p (its elastic
    response), relative to 4 p L / E', and the spread (max - min) / mean of the pores' net
    pressure over the inner 0.8 (uniform at the K vertex)."""
    profiles = []
    for step in range(prof, len(hist) + 1, prof) if prof else []:
        dump = os.path.join(out, f"prof.{step}.dump")
        if not os.path.exists(dump):
            continue
        h = hist[step - 1]
        x, w, _ = openings(out, line, xy0, f"prof.{step}.dump")
        P = np.loadtxt(os.path.join(out, f"prof.{step}.pores"), comments="#", ndmin=2)
        T = np.loadtxt(os.path.join(out, f"prof.{step}.throats"), comments="#", ndmin=2)
        nodes = np.unique(T[T[:, 4] > 0][:, 2:4].astype(int).ravel())
        nodes = nodes[(nodes >= 0) & (nodes < len(P))]
        px, pp = P[nodes, 0] - c, P[nodes, 2] - s_yy
        L, p = h["L"], h["p"]
        xm = 0.5 * (h["L_right"] - h["L_left"])    # the crack's centre (its half-length: L)
        inner = np.abs(x - xm) < 0.9 * L
        ws = 4.0 * p / E * np.sqrt(np.maximum((x + h["L_left"]) * (h["L_right"] - x), 0.0))
        mid = pp[np.abs(px - xm) < 0.8 * L]
        w_in = float(np.mean(w[np.abs(x) < 1.0]))
        o, q = np.argsort(x), np.argsort(px)
        profiles.append({
            "step": step, "t": h["t"], "L": L, "L_right": h["L_right"], "L_left": h["L_left"],
            "p": p, "w_inlet": w_in, "L_K": h["L_K"], "w0_K": h["w0_K"], "p_K": h["p_K"],
            "w0_M": h["w0_M"], "p_M": h["p_M"],
            "w_inlet_error_K": w_in / h["w0_K"] - 1, "w_inlet_error_M": w_in / h["w0_M"] - 1,
            "opening_rms_sneddon": float(np.sqrt(np.mean((w[inner] - ws[inner]) ** 2))
                                         / (4.0 * p * L / E)) if inner.any() and p > 0 else None,
            "pressure_spread": float((mid.max() - mid.min()) / mid.mean())
                               if len(mid) and mid.mean() > 0 else None,
            "x": x[o].tolist(), "w": w[o].tolist(), "px": px[q].tolist(), "pp": pp[q].tolist()})
    for f in os.listdir(out):
        if f.startswith("prof.") and f.endswith((".dump", ".pores", ".throats")):
            os.remove(os.path.join(out, f))
    return profiles


def plot_profiles(plt, profiles, E, path, title):
    """profiles.png: the opening along the crack's line and the pores' net pressure on it at
    each profile's time, with Sneddon's ellipse for the lattice's own tips and p and the K
    vertex's opening and pressure at that time (K_Ic), and the M vertex's at the inlet"""
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    for k, pr in enumerate(profiles):
        col = f"C{k}"
        p = pr["p"]
        xx = np.linspace(-pr["L_left"], pr["L_right"], 200)
        ax[0].plot(pr["x"], pr["w"], "o", ms=2, color=col, label=f"t = {pr['t']:g}")
        ax[0].plot(xx, 4 * p / E * np.sqrt(np.maximum((xx + pr["L_left"]) * (pr["L_right"] - xx),
                                                       0.0)), "-", color=col, lw=0.8)
        xk = np.linspace(-pr["L_K"], pr["L_K"], 200)
        ax[0].plot(xk, pr["w0_K"] * np.sqrt(np.maximum(1 - (xk / pr["L_K"]) ** 2, 0.0)), "--",
                   color=col, lw=0.8)
        ax[1].plot(pr["px"], pr["pp"], "o", ms=2, color=col, label=f"t = {pr['t']:g}")
        ax[1].axhline(pr["p_K"], ls="--", color=col, lw=0.8)
        ax[0].plot([0.0], [pr["w0_M"]], "x", color=col)
        ax[1].plot([0.0], [pr["p_M"]], "x", color=col)
    ax[0].set_xlabel("x")
    ax[0].set_ylabel("opening")
    ax[0].set_title("lines: Sneddon (own tips, p); dashed: K vertex; x: M vertex's inlet",
                    fontsize=8)
    ax[0].legend(fontsize=7)
    ax[1].set_xlabel("x (pores on the crack's line)")
    ax[1].set_ylabel("net pressure")
    ax[1].set_title("dashed: K vertex; x: M vertex's inlet", fontsize=8)
    fig.suptitle(title)
    save(plt, fig, path)


def kgd(a0, width, seed, out, K_Ic, steps=40, K_m=None, lam=1e-8, force="cell", uniform=False,
        matrix_flow="no", cav="0", confine=0.0, tension=False, pot="huang2013", run_steps=None):
    """A crack cut to half-length a0, guided along y = centre (only the beams that cross it can
    break, with the paper's constants, or those of pot: crack.LATTICES), fed at a constant rate at its centre, impermeable
    matrix, no confinement (confine > 0: a biaxial stress, reached before the injection; the
    vertices take the net pressure); half-length (from the broken beams, mean of the two wings), inlet
    opening and pressure against time, against the K vertex with the toughness K_Ic measured
    on the same kind of path (case toughness --guided) and against the M vertex. K_m None: the
    toughness regime (fracture conductance lambda / kmatrix 1e10, K_m about 5); else the rate
    and viscosity mu' = 12 kmatrix fstore / lambda that give this K_m (with K_Ic) and the same
    length at the end for the vertex of the shorter crack (the M vertex up to K_m of about 2,
    the K vertex above: a rate set by the M vertex alone left the K vertex short of the cut at
    K_m 50, and nothing broke)."""
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    # the lattice's E' and nu (of pot: its beams were set by use_potential)
    E, nu = LATTICES[pot]["E"], LATTICES[pot]["nu"]
    data, cuts, xy0, bond, path = cracked_packing(out, width, a0, seed, guided=True)
    # grown to about 0.3 of the half-width at the end
    lmax = 0.3 * 0.5 * width
    dt = 1.0
    Kp = 4.0 * math.sqrt(2.0 / math.pi) * K_Ic
    # the rate at which the K vertex reaches lmax at the end
    q_K = 2.0 * math.sqrt(math.pi) * K_Ic * lmax ** 1.5 / E / (steps * dt)
    if K_m is None:
        km = lam * 1e-10
        q = q_K
    else:
        P = (Kp / K_m) ** 4 / E ** 3    # mu' Q0
        # the higher rate of the two vertices: the shorter vertex reaches lmax
        q = max(m_vertex_rate(lmax, steps * dt, E, P), q_K)
        km = lam * P / q / 12.0
    mu = 12.0 * km / lam
    bc = path_coeff(seed, uniform, tension)
    # confine: a biaxial stress of about this (compression positive), from the strain that
    # gives it in the lattice (E' and nu of examples/uniaxial); the stress reached is measured
    # (confine.txt) and taken off the crack's pressure: the net pressure of the vertices
    conf = confine * (1.0 - nu) / E
    # the profiles: discs and pores every steps // 4 steps (a quarter, half, three quarters and
    # the end of the run where 4 divides steps)
    prof = 0 if run_steps else max(steps // 4, 1)
    wall, _ = run_lmp(out, data, width, {
        "q": q, "dt": dt, "steps": (run_steps or steps) - 1, "force": force, "lam": lam,
        "km": km, "por": 0.1, "bc1": UNBREAKABLE.format(seed=seed), "bc2": bc,
        "maxiter": 100, "couple": 1e-6, "matrix": matrix_flow, "cav": cav, "conf": conf,
        "prof": prof})
    s_yy = s_xx = 0.0
    if confine > 0.0:
        s_yy, s_xx = np.loadtxt(os.path.join(out, "confine.txt"))
    st = np.loadtxt(os.path.join(out, "steps.txt"), ndmin=2)
    # one row per step (fix print also writes at the setup of each run)
    _, keep = np.unique(st[::-1, 0], return_index=True)
    st = st[::-1][keep]
    st = st[st[:, 0] > 0]
    if run_steps:    # the first run_steps steps of the case only (a test): its rows, unmeasured
        return {"steps": st.tolist(), "wall_s": wall}
    br = np.loadtxt(os.path.join(out, "breaks.txt"), comments="#", ndmin=2)
    t, p, inj, matrix_stored = st[:, 0], st[:, 1] - s_yy, st[:, 2], st[:, 3]
    c = 0.5 * width
    tip_r, tip_l = cuts[:, 2].max(), -cuts[:, 2].min()
    hist = []
    step_of = np.arange(1, len(t) + 1)
    for k, tk in enumerate(t):
        done = br[br[:, 0] <= step_of[k]] if len(br) else br
        xr = done[:, 4] - c if len(done) else np.array([])
        lr, ll = wing(tip_r, xr[xr > 0]), wing(tip_l, -xr[xr < 0])
        L = 0.5 * (lr + ll)
        Lk, w0k, pk = k_vertex(tk, E, K_Ic, q)
        Lm, w0m, pm = m_vertex(tk, E, mu, q)
        hist.append({"t": float(tk), "L": float(L), "L_right": float(lr), "L_left": float(ll),
                     "p": float(p[k]), "L_K": Lk, "p_K": pk,
                     "w0_K": w0k, "L_M": Lm, "p_M": pm, "w0_M": w0m, "broken": int(st[k, 5]),
                     "leak_fraction": float(matrix_stored[k] / max(inj[k], 1e-300))})
    # beams the confinement alone broke (step 0, before the injection), and the wings they
    # made of the cut: a crack the fluid did not open
    conf_br = br[br[:, 0] < 1] if len(br) else br
    x0 = conf_br[:, 4] - c if len(conf_br) else np.array([])
    L_conf = 0.5 * (wing(tip_r, x0[x0 > 0]) + wing(tip_l, -x0[x0 < 0]))
    opened = any(h["p"] > 0.0 for h in hist)
    if hist[-1]["broken"] == 0:
        print(f"kgd: no beam broke in {steps} steps (the pressure {hist[-1]['p']:.3g} stayed "
              f"below the cut's critical one): no errors against the vertices; a larger --K "
              f"raises the rate, which K_Ic sets", file=sys.stderr)
    elif not opened:
        print(f"kgd: the fluid's pressure stayed below the confining stress {s_yy:.3g} in all "
              f"{steps} steps (net {hist[-1]['p']:.3g} at the end): the crack did not open, no "
              f"errors against the vertices; a larger --K raises the rate, or confine less "
              f"(--confine)", file=sys.stderr)
    if L_conf > 0.5 * (tip_r + tip_l) + 1e-9:
        print(f"kgd: the confinement alone broke {len(conf_br)} of the "
              f"{hist[-1]['broken']} broken beams, before the injection, and lengthened the cut "
              f"to a half-length of {L_conf / bond:.3g} bond lengths "
              f"(a0 = {a0 / bond:.3g}): the crack the fluid drives starts from that, not a0",
              file=sys.stderr)
    xs, w, _ = openings(out, cuts, xy0)
    profiles = kgd_profiles(out, np.vstack([cuts, path]) if len(path) else cuts, xy0, prof,
                            hist, E, s_yy, c)
    w_inlet = float(np.mean(w[np.abs(xs) < 1.0]))
    # the toughness the crack propagates against: K_I = p sqrt(pi L) in the states that the
    # next step's breaks advance from (the crack arrested at its strongest point so far)
    k_adv = [h["p"] * math.sqrt(math.pi * h["L"]) for h, nxt in zip(hist, hist[1:])
             if nxt["broken"] > h["broken"] and h["L"] > 1.5 * a0 and h["p"] > 0.0]
    K_prop = float(np.mean(k_adv)) if k_adv else None
    # errors over the second half of the run (the crack well past its cut length), against
    # the K vertex with the initiation toughness K_Ic and with K_prop
    # (with a net pressure: a state under the confining stress is not the vertices')
    late = [h for h in hist[len(hist) // 2:] if h["L"] > 1.5 * a0 and h["p"] > 0.0]
    if hist[-1]["broken"] > 0 and opened and hist[-1]["L"] <= 1.5 * a0:
        print(f"kgd: the crack grew to a half-length of {hist[-1]['L'] / a0:.3g} a0 only, short "
              f"of the 1.5 a0 past which its errors are measured: no errors against the "
              f"vertices; a larger --K raises the rate, which K_Ic sets", file=sys.stderr)
    eL = [h["L"] / h["L_K"] - 1 for h in late]
    ep = [h["p"] / h["p_K"] - 1 for h in late]
    eLp, epp = [], []
    if K_prop:
        for h in late:
            Lk, _, pk = k_vertex(h["t"], E, K_prop, q)
            eLp.append(h["L"] / Lk - 1)
            epp.append(h["p"] / pk - 1)
    # L ~ t^alpha over the late phase (2/3 at the vertex)
    tl = np.array([h["t"] for h in late])
    alpha = float(np.polyfit(np.log(tl), np.log([h["L"] for h in late]), 1)[0]) \
        if len(late) > 2 else None
    eLm = [h["L"] / h["L_M"] - 1 for h in late]
    epm = [h["p"] / h["p_M"] - 1 for h in late]
    res = {"case": "kgd", "regime": "toughness" if K_m is None else f"K_m {K_m}", "a0": a0,
           "pot": pot,
           "uniform_path": uniform, "tension_path": tension,
           "matrix": matrix_flow, "cavitation": cav,
           "confine": confine, "confining_stress_yy": float(s_yy),
           "confining_stress_xx": float(s_xx),
           "t_om": E ** 2 * mu / s_yy ** 3 if s_yy > 0 else None,
           "width": width, "seed": seed,
           "K_Ic": K_Ic, "E": E, "Q0": q, "mu_prime": mu,
           "K_m": Kp * (E ** 3 * mu * q) ** -0.25,
           "L_error_mean_M": float(np.mean(eLm)) if eLm else None,
           "p_error_mean_M": float(np.mean(epm)) if epm else None,
           "bonds_per_half_length_end": hist[-1]["L"] / bond,
           "confinement_breaks": len(conf_br),
           "bonds_per_half_length_confinement": L_conf / bond,
           "L_error_mean": float(np.mean(eL)) if eL else None,
           "L_error_max": float(np.max(np.abs(eL))) if eL else None,
           "p_error_mean": float(np.mean(ep)) if ep else None,
           "p_error_max": float(np.max(np.abs(ep))) if ep else None,
           "K_prop": K_prop, "K_prop_sd": float(np.std(k_adv, ddof=1)) if len(k_adv) > 1 else None,
           "advances": len(k_adv),
           "L_error_mean_Kprop": float(np.mean(eLp)) if eLp else None,
           "p_error_mean_Kprop": float(np.mean(epp)) if epp else None,
           "p_error_max_Kprop": float(np.max(np.abs(epp))) if epp else None,
           "L_exponent": alpha,
           "w_inlet_end": w_inlet, "w0_K_end": hist[-1]["w0_K"], "w0_M_end": hist[-1]["w0_M"],
           "w_inlet_error_end": w_inlet / hist[-1]["w0_K"] - 1,
           "w_inlet_error_end_M": w_inlet / hist[-1]["w0_M"] - 1,
           "opening_rms_sneddon_end": profiles[-1]["opening_rms_sneddon"] if profiles else None,
           "pressure_spread_end": profiles[-1]["pressure_spread"] if profiles else None,
           "profiles": profiles, "history": hist, "wall_time_s": wall}
    with open(os.path.join(out, "crack.json"), "w") as f:
        json.dump(res, f, indent=1)
    plt = pyplot()
    if plt:
        tt = np.array([h["t"] for h in hist])
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        ax[0].plot(tt, [h["L"] for h in hist], "o", ms=3, label="lattice")
        ax[0].plot(tt, [h["L_K"] for h in hist], "k-", label="K vertex, K_Ic")
        if K_prop:
            kp = [k_vertex(x, E, K_prop, q) for x in tt]
            ax[0].plot(tt, [v[0] for v in kp], "k--", label="K vertex, K_prop")
            ax[1].plot(tt, [v[2] for v in kp], "k--", label="K vertex, K_prop")
        ax[0].set_xlabel("t")
        ax[0].set_ylabel("half-length L")
        ax[1].plot(tt, [h["p"] for h in hist], "o", ms=3, label="lattice")
        ax[1].plot(tt, [h["p_K"] for h in hist], "k-", label="K vertex, K_Ic")
        ax[0].plot(tt, [h["L_M"] for h in hist], "r-", label="M vertex")
        ax[1].plot(tt, [h["p_M"] for h in hist], "r-", label="M vertex")
        ax[0].legend()
        ax[1].set_xlabel("t")
        ax[1].set_ylabel("net pressure")
        ax[1].set_ylim(0, 2 * max(max(h["p_K"], h["p_M"], h["p"]) for h in hist[len(hist) // 4:]))
        fig.suptitle(f"KGD, K_m = {res['K_m']:.2g}: a0 = {a0}, {width} x {width}, seed {seed}")
        save(plt, fig, os.path.join(out, "kgd.png"))
        if profiles:
            plot_profiles(plt, profiles, E, os.path.join(out, "profiles.png"),
                          f"KGD, K_m = {res['K_m']:.2g}: a0 = {a0}, {width} x {width}, seed {seed}")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", choices=["sneddon", "toughness", "kgd"])
    ap.add_argument("--a", type=float, nargs="+", default=[12.0])
    ap.add_argument("--width", type=float, default=None, help="default 20 a")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--force", default="cell", choices=["cell", "yes"])
    ap.add_argument("--guided", action="store_true", help="toughness: only the path's beams break")
    ap.add_argument("--uniform", action="store_true",
                    help="the path's beams with the mean thresholds, no spread (kgd; toughness with --guided)")
    ap.add_argument("--tension", action="store_true",
                    help="toughness, kgd: the path's beams break in tension alone (no rotation term)")
    ap.add_argument("--K", type=float, default=None, help="kgd: K_Ic (default: measured, guided)")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--matrix", default="no", choices=["yes", "no"],
                    help="kgd: fix hfrac/flow matrix (default no: no flow through intact rock)")
    ap.add_argument("--cav", default="0",
                    help="kgd: fix hfrac/flow cavitation, the floor of the fluid pressure (default 0: "
                         "a crack the fluid has not reached holds a void, not a suction), or no")
    ap.add_argument("--confine", type=float, default=0.0,
                    help="kgd: a biaxial confining stress (compression positive; the vertices "
                         "then take the net pressure)")
    ap.add_argument("--run-steps", type=int, default=None,
                    help="kgd: run the first N of --steps only (the rate stays that of --steps), "
                         "and write their rows unmeasured (a test)")
    ap.add_argument("--Km", type=float, default=None,
                    help="kgd: the dimensionless toughness (default: the toughness regime, about 5)")
    ap.add_argument("--pot", default=None,
                    help="toughness, kgd: the beams of potentials/POT.hfrac (default the paper's "
                         "constants; kgd: one of crack.LATTICES)")
    ap.add_argument("--out", default="crack_out")
    a = ap.parse_args(argv)
    if a.steps < 1 or not all(x > 0.0 for x in a.a) or (a.width is not None and not a.width > 0.0):
        ap.error("--steps must be at least 1, --a and --width positive")
    if a.pot and a.case == "kgd" and a.pot not in LATTICES:
        ap.error(f"kgd --pot needs the lattice's E', nu and K_Ic (crack.LATTICES): one of "
                 f"{', '.join(sorted(LATTICES))}, not {a.pot}")
    lat = LATTICES[a.pot if a.pot in LATTICES else "huang2013"]
    if not 0.0 <= a.confine < 0.1 * lat["E"]:
        ap.error(f"--confine must be >= 0 and below 0.1 E' = {0.1 * lat['E']:g} (a strain of "
                 f"{10 * (1 - lat['nu']):.1f} %), not {a.confine:g}")
    if a.pot:
        if a.case == "sneddon" or a.uniform:
            ap.error("--pot is for the toughness and kgd cases without --uniform")
        use_potential(a.pot)
    if a.run_steps is not None and (a.case != "kgd" or not 1 <= a.run_steps <= a.steps):
        ap.error(f"--run-steps is for kgd and must lie in [1, --steps = {a.steps}], not "
                 f"{a.run_steps}")
    if a.tension and (a.case == "sneddon" or a.pot):
        ap.error("--tension is for the toughness and kgd cases without --pot")
    t = time.perf_counter()
    if a.case == "sneddon":
        width = a.width or 20 * a.a[0]
        res = sneddon(a.a[0], width, a.seed, a.out, a.force)
    elif a.case == "toughness":
        res = toughness(a.a, a.seeds, a.out, (a.width or 20.0), a.force, a.guided, a.uniform,
                        a.tension)
    else:
        width = a.width or 40 * a.a[0]
        K = a.K or (LATTICES[a.pot]["K_Ic"] if a.pot else K_IC_TENSION if a.tension
                    else K_IC_UNIFORM if a.uniform else K_IC_GUIDED)
        res = kgd(a.a[0], width, a.seed, a.out, K, a.steps, a.Km, force=a.force, uniform=a.uniform,
                  matrix_flow=a.matrix, cav=a.cav, confine=a.confine, tension=a.tension,
                  pot=a.pot or "huang2013", run_steps=a.run_steps)
    print(json.dumps({k: v for k, v in res.items() if k != "cases"}, indent=1))
    print(f"{time.perf_counter() - t:.1f} s -> {a.out}")


if __name__ == "__main__":
    main()
