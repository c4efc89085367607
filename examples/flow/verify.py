#!/usr/bin/env python3
"""Verification of fix hfrac/flow against closed-form solutions (issue 4). Each case writes
its inputs and outputs to OUT/<case>/ and returns its measured errors; the command line writes
them all to OUT/verify.json (keys: see README.md).

  ./hfrac python examples/flow/verify.py [--out DIR] [--cases theis erfc cubic balance contrast ranks]

The unit tests (unittest/test_flow.py) run the same cases and assert the tolerances.
"""
import argparse
import json
import math
import os
import re
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(TOP, "python"))

from hfrac import triangular_lattice, write_data  # noqa: E402
from hfrac.packing import pack, write_triangles  # noqa: E402
from hfrac.run import header as run_header, lmp  # noqa: E402


def header(data, newton="on on"):
    """The disc-network header of the flow cases (ghost cutoff 4.5: broken bonds stay in reach)."""
    return run_header(data, newton, cutoff=4.5)


def run(workdir, text, np_=1, timeout=None):
    """Run lmp on an input text in workdir; returns the wall time (subprocess.TimeoutExpired
    after timeout seconds)."""
    os.makedirs(workdir, exist_ok=True)
    with open(os.path.join(workdir, "in.flow"), "w") as f:
        f.write(text)
    p, wall = lmp(["-in", "in.flow", "-log", "log.lammps", "-screen", "none", "-nocite"], workdir,
                  np_, timeout)
    if p.returncode != 0:
        log = open(os.path.join(workdir, "log.lammps")).read() if os.path.exists(
            os.path.join(workdir, "log.lammps")) else ""
        raise RuntimeError(f"lmp failed in {workdir}:\n{log[-2000:]}\n{p.stdout[-1000:]}{p.stderr[-1000:]}")
    return wall


def pores(path):
    """A pore dump: columns x y p area (nodes at the circumcentres)."""
    return np.loadtxt(path, comments="#")


def printed(path):
    """Rows of a fix print file."""
    return np.atleast_2d(np.loadtxt(path, comments="#"))


def e1(x):
    from scipy.special import exp1
    return exp1(x)


def packing(workdir, width, height, seed, holes=()):
    os.makedirs(workdir, exist_ok=True)
    net = pack(width, height, seed=seed, holes=holes)
    data = os.path.join(workdir, "disc.data")
    write_data(data, net)
    write_triangles(data + ".triangles", net)
    return net, data


# ---------------------------------------------------------------------------------------------


def theis(out, np_=1, seed=1, dt=0.01, tol=1e-10, size=100.0):
    """Line source in intact rock: pressure at radii 5, 10, 15 and times 2.5, 5, 10 against
    dp = q / (4 pi lambda) E1(r^2 n / (4 lambda t)); error = |mean p - mean exact| / mean exact
    over the pores within 0.5 of each radius (pointwise_error: the largest over single pores)."""
    wd = os.path.join(out, "theis" if np_ == 1 else f"theis_np{np_}")
    lam, n, q = 1.0, 0.1, 1.0
    net, data = packing(wd, size, size, seed)
    c = 0.5 * size
    times = (2.5, 5.0, 10.0)
    steps = [int(round(t / dt)) for t in times]
    text = header(data) + f"""timestep {dt}
fix flow all hfrac/flow lambda {lam} porosity {n} tol {tol} source {c} {c} {q} &
    pores {data}.triangles dump {steps[0]} pores
run {steps[-1]}
"""
    wall = run(wd, text, np_)
    res = {"wall_s": wall, "dt": dt, "pores": None, "errors": {}}
    worst = 0.0
    for t, s in zip(times, steps):
        if s % steps[0]:
            continue
        P = pores(os.path.join(wd, f"pores.{s}.pores"))
        res["pores"] = len(P)
        r = np.hypot(P[:, 0] - c, P[:, 1] - c)
        for R in (5.0, 10.0, 15.0):
            m = np.abs(r - R) < 0.5
            exact = q / (4 * math.pi * lam) * e1(r[m] ** 2 * n / (4 * lam * t))
            err = abs(P[m, 2].mean() - exact.mean()) / exact.mean()
            res["errors"][f"r{R:g}_t{t:g}"] = err
            res["pointwise_error"] = max(res.get("pointwise_error", 0.0),
                                         float((np.abs(P[m, 2] - exact) / exact).max()))
            worst = max(worst, err)
    res["max_error"] = worst
    return res


def erfc(out, seed=2, dt=0.01, tol=1e-10):
    """1D diffusion from a fixed-pressure edge: p = erfc(x / (2 sqrt(D t))), D = lambda / n, at
    t = 1, 4, 10; error = max over bins 1 wide in x of |mean p - mean exact| over the pores of the
    bin (the edge pressure is 1); single pores scatter more (pointwise_error), as the pressure
    of a random lattice does."""
    from scipy.special import erfc as erfc_
    wd = os.path.join(out, "erfc")
    lam, n = 1.0, 0.1
    net, data = packing(wd, 100.0, 20.0, seed)
    # the edge: midpoints of the boundary edges with x < 1
    tri = net.triangles
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), axis=1)
    u, cnt = np.unique(e, axis=0, return_counts=True)
    mid = 0.5 * (net.xy[u[cnt == 1, 0]] + net.xy[u[cnt == 1, 1]])
    x0 = mid[mid[:, 0] < 1.0, 0].mean()
    times = (1.0, 4.0, 10.0)
    steps = [int(round(t / dt)) for t in times]
    text = header(data) + f"""timestep {dt}
region left block INF 1 INF INF INF INF
fix flow all hfrac/flow lambda {lam} porosity {n} tol {tol} boundary left pressure 1.0 &
    pores {data}.triangles dump {steps[0]} pores
run {steps[-1]}
"""
    wall = run(wd, text)
    res = {"wall_s": wall, "dt": dt, "errors": {}}
    for t, s in zip(times, steps):
        P = pores(os.path.join(wd, f"pores.{s}.pores"))
        exact = erfc_(np.maximum(P[:, 0] - x0, 0.0) / (2 * math.sqrt(lam / n * t)))
        bins = np.floor(P[:, 0]).astype(int)
        err = [abs(P[bins == k, 2].mean() - exact[bins == k].mean()) for k in np.unique(bins)]
        res["errors"][f"t{t:g}"] = float(max(err))
        res["pointwise_error"] = max(res.get("pointwise_error", 0.0), float(np.abs(P[:, 2] - exact).max()))
    res["max_error"] = max(res["errors"].values())
    return res


def channel(workdir, nx=40, ny=8):
    """A triangular lattice with the bonds between rows ny/2 - 1 and ny/2 broken."""
    return cracked(workdir, nx, ny, [(ny // 2 - 1, -math.inf, math.inf)])


def cubic(out, nx=40, ny=8, b=0.05, tol=1e-12):
    """One open channel (a row of broken bonds, aperture b) between pressures 1 and 0: flow rate
    against the cubic law Q = b^3 / 12 * dp / L, L = the channel's length through the lattice
    (2 (nx - 1) / sqrt(3) on a unit triangular lattice: nodes at the circumcentres zigzag
    across the crack). lambda = kmatrix = 1e-12 makes the matrix flow negligible."""
    wd = os.path.join(out, "cubic")
    net, data, ncut = channel(wd, nx, ny)
    xmax = net.xy[:, 0].max()
    text = header(data) + f"""timestep 1e15
region left block INF 0.4 INF INF INF INF
region right block {xmax - 0.4} INF INF INF INF INF
fix flow all hfrac/flow lambda 1e-12 kmatrix 1e-12 porosity 0.1 aperture {b} tol {tol} &
    boundary left pressure 1.0 boundary right pressure 0.0 pores {data}.triangles
variable qin equal f_flow[28]
variable qout equal -f_flow[30]
fix out all print 1 "${{qin}} ${{qout}}" file flow.txt screen no
run 1
"""
    wall = run(wd, text)
    qin, qout = printed(os.path.join(wd, "flow.txt"))[-1]
    length = 2 * (nx - 1) / math.sqrt(3)
    exact = b ** 3 / 12 / length
    return {"wall_s": wall, "broken": ncut, "q_in": qin, "q_out": qout, "q_cubic": exact,
            "error": abs(qout - exact) / exact, "in_out": abs(qin - qout) / exact}


def balance(out, steps=60, np_=1, seed=3, name="balance", tol=1e-12, dt=1.0, timeout=None,
            couple="1e-6 100", cav=None, q=None, maxiter=None, mono=None):
    """The fracturing wellbore of in.well (fracture storage on): injected - outflow = matrix +
    fracture storage in every step, relative to the largest term of the step: with the volume
    the solve accounts for (max_step_error, the linear residual) and with the fracture volume
    of the discs' positions at the end of the step (max_geo_error, the coupling error). cav: the
    cavitation floor, q the injection rate, maxiter the relaxation's and mono fix hfrac/flow's
    monolithic (in.well's variables; None: in.well's defaults)."""
    wd = os.path.join(out, name)
    net, data = packing(wd, 30.0, 30.0, seed, holes=[("circle", 15.0, 15.0, 2.0)])
    text = f"variable data index {data}\nvariable steps index {int(round(steps))}\n" \
        f"variable tol index {tol}\nvariable dt index {dt}\nvariable couple index \"{couple}\"\n" + \
        (f"variable cav index {cav}\n" if cav is not None else "") + \
        (f"variable q index {q}\n" if q is not None else "") + \
        (f"variable maxiter index {maxiter}\n" if maxiter is not None else "") + \
        (f"variable mono index {mono}\n" if mono is not None else "") + \
        open(os.path.join(HERE, "in.well")).read()
    wall = run(wd, text, np_, timeout)
    rows = printed(os.path.join(wd, "balance.txt"))[1:]    # row 0: the setup of the run
    breaks = open(os.path.join(wd, "breaks.txt")).read().splitlines()[1:]
    log = open(os.path.join(wd, "log.lammps")).read()
    most = [int(v) for v in re.findall(r"at most (\d+) in one sequence", log)]
    return {"wall_s": wall, "max_step_error": float(rows[:, 1].max()), "broken": int(rows[-1, 2]),
            "max_geo_error": float(rows[:, 6].max()), "couple_solves": int(rows[:, 7].sum()),
            "couple_most": max(most) if most else 0,
            "p_well_max": float(rows[:, 0].max()), "p_well": rows[:, 0].tolist(),
            "breaks": [" ".join(l.split()[:3]) for l in breaks]}


def contrast(out, tol=1e-12):
    """Fracture/matrix conductance ratios 1e0 .. 1e14 and time steps 1e-3 .. 1e3 on a small
    lattice with an open channel, fixed pressures 1 and 0 and initial pressure 0.5: pressures
    finite, inside [0, 1] (discrete maximum principle), and equal to a direct solve (Eigen, of the
    same system) within 10 * cond * tol, cond the condition number of the scaled matrix."""
    wd = os.path.join(out, "contrast")
    net, data, _ = channel(wd, 12, 6)
    xmax = net.xy[:, 0].max()
    b, lam = 0.01, 1.0
    cases = []
    for ratio_exp in range(0, 15, 2):
        # T_f / T_m = b^3 / (12 kmatrix w) with w = 1
        k0 = b ** 3 / 12 / 10.0 ** ratio_exp
        for dt_exp in range(-3, 4):
            cases.append((ratio_exp, dt_exp, k0))
    lines = []
    for ratio_exp, dt_exp, k0 in cases:
        lines.append(f"""clear
{header(data)}timestep 1e{dt_exp}
region left block INF 0.4 INF INF INF INF
region right block {xmax - 0.4} INF INF INF INF INF
fix flow all hfrac/flow lambda {lam} kmatrix {k0:.6e} porosity 0.1 aperture {b} tol {tol} p0 0.5 &
    boundary left pressure 1.0 boundary right pressure 0.0 pores {data}.triangles verify yes &
    dump 1 c{ratio_exp}_{dt_exp}
fix out all print 1 "{ratio_exp} {dt_exp} $(f_flow[12]) $(f_flow[13]) $(f_flow[8]) $(f_flow[9])" append contrast.txt screen no
run 1
""")
    if os.path.exists(os.path.join(wd, "contrast.txt")):
        os.remove(os.path.join(wd, "contrast.txt"))
    wall = run(wd, "\n".join(lines))
    rows = printed(os.path.join(wd, "contrast.txt"))
    res = {"wall_s": wall, "cases": []}
    for r in rows[rows[:, 3] > 0]:    # fix print also writes a row at the setup of each run
        stem = os.path.join(wd, f"c{int(r[0])}_{int(r[1])}.1")
        P = pores(stem + ".pores")[:, 2]
        # against the elimination of reference_solve, which shares nothing with the fix's solvers
        # (verify yes solves the fix's own assembled system)
        ref = reference_solve(stem + ".pores", stem + ".throats", 10.0 ** r[1], 0.1, 0.5, [1.0, 0.0])
        res["cases"].append({"ratio_exp": int(r[0]), "dt_exp": int(r[1]), "diff_direct": r[2],
                             "diff_reference": float(np.abs(P - ref).max()),
                             "cond": r[3], "iterations": int(r[4]), "relres": r[5],
                             "p_min": float(P.min()), "p_max": float(P.max()),
                             "finite": bool(np.isfinite(P).all())})
    res["max_diff_direct"] = max(c["diff_direct"] for c in res["cases"])
    res["max_diff_reference"] = max(c["diff_reference"] for c in res["cases"])
    res["max_cond"] = max(c["cond"] for c in res["cases"])
    res["tol"] = tol
    return res


def cracked(workdir, nx, ny, segments):
    """A triangular lattice with the bonds between rows j and j + 1 broken where their middle
    lies in x0 <= x <= x1, for each (j, x0, x1) of segments; the pores are every 3-cycle of the
    full lattice."""
    os.makedirs(workdir, exist_ok=True)
    net = triangular_lattice(nx, ny, periodic=(False, False))
    row = np.round(net.xy[:, 1] / (math.sqrt(3) / 2)).astype(int)
    b = net.bonds
    lo = np.minimum(row[b[:, 0]], row[b[:, 1]])
    across = row[b[:, 0]] != row[b[:, 1]]
    xm = 0.5 * (net.xy[b[:, 0], 0] + net.xy[b[:, 1], 0])
    cut = np.zeros(len(b), dtype=bool)
    for j, x0, x1 in segments:
        cut |= across & (lo == j) & (xm >= x0) & (xm <= x1)
    adj = [set() for _ in range(net.n)]
    for i, j in b:
        adj[i].add(j)
        adj[j].add(i)
    net.triangles = np.array(sorted({tuple(sorted((i, j, k))) for i in range(net.n) for j in adj[i]
                                     for k in adj[i] & adj[j]}))
    write_triangles(os.path.join(workdir, "disc.data.triangles"), net)
    net.bonds = b[~cut]
    data = os.path.join(workdir, "disc.data")
    write_data(data, net)
    return net, data, int(cut.sum())


def reference_solve(pores_path, throats_path, dt, porosity, p0, fixed, rates=()):
    """One backward Euler step of the dumped lattice, solved by Gaussian elimination that keeps
    the conductances and the storage apart (Grassmann-Taksar-Heyman style): every operation
    adds positive numbers, so the answer is accurate to rounding componentwise, whatever the
    contrast; a plain LU of the same matrix loses the storage of a highly conductive cluster
    to cancellation. Independent of the fix's own solvers. fixed: boundary values by index;
    rates: injection rates of the rate boundaries (nodes after the pores, in order)."""
    P = pores(pores_path)
    th = np.atleast_2d(np.loadtxt(throats_path, comments="#"))
    n = len(P) + len(rates)
    s = np.zeros(n)    # conductance to ground: storage, and fixed boundaries
    s[:len(P)] = porosity * P[:, 3] / dt
    g = s * p0
    g[len(P):] = rates
    T = np.zeros((n, n))
    for _, _, a, b, _, _, c in th:
        a, b = int(a), int(b)
        if b >= 0:
            T[a, b] += c
            T[b, a] += c
        elif b <= -2:
            s[a] += c
            g[a] += c * fixed[-2 - b]
    order, d = [], np.zeros(n)
    alive = np.ones(n, dtype=bool)
    for k in range(n):    # eliminate in index order
        alive[k] = False
        tk = T[k] * alive
        d[k] = s[k] + T[k].sum()
        nb = np.nonzero(tk)[0]
        w = tk[nb] / d[k]
        T[np.ix_(nb, nb)] += np.outer(tk[nb], w)
        T[nb, nb] -= tk[nb] * w    # no self-conductance
        s[nb] += w * s[k]
        g[nb] += w * g[k]
        T[nb, k] = 0.0
        order.append(k)
    p = np.zeros(n)
    for k in reversed(order):
        p[k] = (g[k] + T[k] @ p) / d[k]
    return p


def isolated(out, tol=1e-12):
    """Isolated cracks at fracture/matrix contrasts 1e0 .. 1e14: a 24 x 10 lattice between
    pressures 1 (left) and 0 (right), initial pressure 0.5, with two cracks that touch nothing
    (one off the centre, where the steady pressure is far from 0.5) and one open channel across;
    every pore's pressure after one step against reference_solve of the dumped system."""
    wd = os.path.join(out, "isolated")
    nx, ny = 24, 10
    net, data, ncut = cracked(wd, nx, ny, [(2, 3.0, 8.0), (6, 14.0, 19.0), (4, -1.0, nx + 1.0)])
    xmax = net.xy[:, 0].max()
    b, lam, porosity, p0 = 0.01, 1.0, 0.1, 0.5
    lines, cases = [], []
    for ratio_exp in range(0, 15, 2):
        k0 = b ** 3 / 12 / 10.0 ** ratio_exp
        for dt_exp in (-2, 0, 2):
            cases.append((ratio_exp, dt_exp))
            lines.append(f"""clear
{header(data)}timestep 1e{dt_exp}
region left block INF 0.4 INF INF INF INF
region right block {xmax - 0.4} INF INF INF INF INF
fix flow all hfrac/flow lambda {lam} kmatrix {k0:.17e} porosity {porosity} aperture {b} tol {tol} &
    p0 {p0} boundary left pressure 1.0 boundary right pressure 0.0 pores {data}.triangles &
    dump 1 i{ratio_exp}_{dt_exp}
run 1
""")
    wall = run(wd, "\n".join(lines))
    res = {"wall_s": wall, "broken": ncut, "cases": []}
    for ratio_exp, dt_exp in cases:
        stem = os.path.join(wd, f"i{ratio_exp}_{dt_exp}.1")
        p = pores(stem + ".pores")[:, 2]
        ref = reference_solve(stem + ".pores", stem + ".throats", 10.0 ** dt_exp, porosity, p0,
                              [1.0, 0.0])
        res["cases"].append({"ratio_exp": ratio_exp, "dt_exp": dt_exp,
                             "max_diff": float(np.abs(p - ref).max()),
                             "p_min": float(p.min()), "p_max": float(p.max())})
    res["max_diff"] = max(c["max_diff"] for c in res["cases"])
    return res


def wellbore(out, seed=9, size=30.0, tol=1e-12):
    """Two steps of injection at a rate into a wellbore (a rate boundary node) of a packing,
    outer edge at pressure 0: every pore at the second step against reference_solve (from the
    first step's pressures). On packing seed 9 a pore has two edges on the wellbore, so two
    throats to its node: its matrix row must hold both, also when the matrix is set again."""
    wd = os.path.join(out, "wellbore")
    c = 0.5 * size
    _, data = packing(wd, size, size, seed, holes=[("circle", c, c, 2.0)])
    text = header(data) + """timestep 1.0
region well sphere {c} {c} 0 3.0 side in
region outer block 0.8 {hi} 0.8 {hi} INF INF side out
fix flow all hfrac/flow lambda 1.0 porosity 0.1 tol {tol} boundary well rate 1e-3 &
    boundary outer pressure 0.0 pores {data}.triangles dump 1 w
run 2
""".format(tol=tol, data=data, c=c, hi=size - 0.8)
    wall = run(wd, text)
    th = np.atleast_2d(np.loadtxt(os.path.join(wd, "w.2.throats"), comments="#"))
    P1, P2 = pores(os.path.join(wd, "w.1.pores")), pores(os.path.join(wd, "w.2.pores"))
    to_well = th[th[:, 3] == len(P2)]
    _, per_pore = np.unique(to_well[:, 2], return_counts=True)
    # boundary 0 is the well (a rate; no storage, so its p0 does not matter), 1 the outer edge
    ref = reference_solve(os.path.join(wd, "w.2.pores"), os.path.join(wd, "w.2.throats"), 1.0, 0.1,
                          np.r_[P1[:, 2], 0.0], [None, 0.0], rates=[1e-3])
    diff = np.abs(P2[:, 2] - ref[:len(P2)]).max() / np.abs(ref).max()
    return {"wall_s": wall, "pores_with_two_well_throats": int((per_pore > 1).sum()),
            "max_diff": float(diff)}


def ranks(out, nps=(1, 2, 4)):
    """hypre solutions for 1, 2 and 4 ranks (Theis case, smaller): largest pressure difference
    relative to the largest pressure."""
    runs = {}
    for np_ in nps:
        wd = os.path.join(out, f"ranks_np{np_}")
        net, data = packing(wd, 40.0, 40.0, 5)
        text = header(data) + f"""timestep 0.05
fix flow all hfrac/flow lambda 1 porosity 0.1 tol 1e-12 source 20 20 1.0 &
    pores {data}.triangles dump 20 pores
run 20
"""
        run(wd, text, np_)
        runs[np_] = pores(os.path.join(wd, "pores.20.pores"))[:, 2]
    ref = runs[nps[0]]
    return {"max_rel_diff": {str(k): float(np.abs(v - ref).max() / np.abs(ref).max())
                             for k, v in runs.items()}}


CASES = {"theis": theis, "erfc": erfc, "cubic": cubic, "balance": balance, "contrast": contrast,
         "isolated": isolated, "wellbore": wellbore,
         "ranks": ranks}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(os.getcwd(), "flow_verify"))
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--json", help="also write the results to this file")
    a = ap.parse_args(argv)
    a.out = os.path.abspath(a.out)
    os.makedirs(a.out, exist_ok=True)
    res = {}
    for name in a.cases:
        res[name] = CASES[name](a.out)
        summary = {k: v for k, v in res[name].items() if not isinstance(v, (list, dict))}
        print(name, json.dumps(summary))
    for path in [os.path.join(a.out, "verify.json")] + ([a.json] if a.json else []):
        with open(path, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
