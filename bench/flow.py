#!/usr/bin/env python3
"""Benchmarks of fix hfrac/flow (issue 4). Prints tables; writes bench/results/flow_{error,perf}.{md,json}
(runs go to bench/out/flow/, not kept).

  ./hfrac bench flow error   pressure error against wall time: time step and lattice resolution
                             (against Theis), linear solver tolerance and time step (against a tight
                             reference run of the fracturing well of examples/flow)
  ./hfrac bench flow perf    flow-solve time per step and per million pores, setup against solve,
                             AMG iterations, at 1e4, 1e5, 1e6 pores with a fracture network,
                             serial and 2 ranks   [--sizes 1e4 1e5 1e6]
"""
import argparse
import json
import math
import os
import re
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(TOP, "examples", "flow"))
sys.path.insert(0, os.path.join(TOP, "python"))
import verify  # noqa: E402
from hfrac import Network, write_data  # noqa: E402
from hfrac.packing import write_triangles  # noqa: E402
from hfrac.run import markdown_table  # noqa: E402

OUT = os.path.join(HERE, "out", "flow")
RESULTS = os.path.join(HERE, "results")


def table(rows, cols):
    return markdown_table(rows, cols, 4)


def flow_times(log):
    text = open(log).read()
    # the last run's end-of-run line (with cavitation a line on the floor follows it)
    text = [ln for ln in text.splitlines()
            if ln.startswith("fix hfrac/flow: ") and "AMG setups" in ln][-1]
    m = re.search(r"assembly ([\d.]+) s, AMG setup ([\d.]+) s, Krylov solve ([\d.]+) s, "
                  r"(?:direct solve ([\d.]+) s, )?gather and volumes ([\d.]+) s", text)
    setups = int(re.search(r"(\d+) AMG setups", text).group(1))
    return {"assembly": float(m.group(1)), "setup": float(m.group(2)), "solve": float(m.group(3)),
            "direct": float(m.group(4) or 0.0), "gather": float(m.group(5)), "setups": setups}


# ------------------------------------------------------------------------------------ error


def theis_error(wd, dt, scale=1.0):
    """Theis on a 60 x 60 packing whose radii are scaled by scale; error at r = 8, 12 and t = 4."""
    from hfrac.packing import pack
    os.makedirs(wd, exist_ok=True)
    net = pack(60.0, 60.0, r_min=scale / 3, r_max=2 * scale / 3, seed=1)
    data = os.path.join(wd, "disc.data")
    write_data(data, net)
    write_triangles(data + ".triangles", net)
    t_end = 4.0
    steps = int(round(t_end / dt))
    text = verify.header(data) + f"""timestep {dt}
fix flow all hfrac/flow lambda 1 porosity 0.1 tol 1e-10 source 30 30 1.0 pores {data}.triangles &
    dump {steps} pores
run {steps}
"""
    verify.run(wd, text)
    P = verify.pores(os.path.join(wd, f"pores.{steps}.pores"))
    r = np.hypot(P[:, 0] - 30, P[:, 1] - 30)
    err = 0.0
    for R in (8.0, 12.0):
        m = np.abs(r - R) < 0.5 * scale
        exact = 1 / (4 * math.pi) * verify.e1(r[m] ** 2 * 0.1 / (4 * t_end))
        err = max(err, abs(P[m, 2].mean() - exact.mean()) / exact.mean())
    t = flow_times(os.path.join(wd, "log.lammps"))
    return err, t["assembly"] + t["setup"] + t["solve"] + t["gather"], len(P)


def well_trace(wd, tol=1e-12, dt=1.0, steps=26):
    """The fracturing well of examples/flow/in.well over the same physical time: the well
    pressure at whole times, the broken bonds, the wall time and the flow times."""
    r = verify.balance(os.path.dirname(wd), steps=steps / dt, name=os.path.basename(wd), tol=tol,
                       dt=dt, timeout=300)
    stride = int(round(1 / dt))
    t = flow_times(os.path.join(wd, "log.lammps"))
    return np.array(r["p_well"])[stride - 1::stride], r["broken"], r["wall_s"], t


WELL_DT_T = 21
PARTS = ["theis_dt", "theis_resolution", "well_tol", "well_dt"]


def error(args):
    # --parts reruns some parts and keeps the others from the last results
    path = os.path.join(RESULTS, "flow_error.json")
    res = json.load(open(path)) if os.path.exists(path) else {}
    for part in args.parts:
        res[part] = []
    parts = set(args.parts)
    for dt in (0.2, 0.1, 0.05, 0.025, 0.0125) if "theis_dt" in parts else ():
        e, w, n = theis_error(os.path.join(OUT, f"theis_dt{dt}"), dt)
        res["theis_dt"].append({"dt": dt, "pores": n, "error": e, "flow_wall_s": w})
    for scale in (1.5, 1.0, 0.7, 0.5) if "theis_resolution" in parts else ():
        e, w, n = theis_error(os.path.join(OUT, f"theis_res{scale}"), 0.025, scale)
        res["theis_resolution"].append({"radius_scale": scale, "pores": n, "error": e, "flow_wall_s": w})
    if "well_tol" in parts:
        ref, nb_ref, _, _ = well_trace(os.path.join(OUT, "well_ref"), tol=1e-14)
    for tol in (1e-4, 1e-6, 1e-8, 1e-10, 1e-12) if "well_tol" in parts else ():
        p, nb, wall, t = well_trace(os.path.join(OUT, f"well_tol{tol}"), tol=tol)
        res["well_tol"].append({"tol": tol, "error": float(np.abs(p - ref).max() / ref.max()),
                                "broken": int(nb), "broken_ref": int(nb_ref),
                                "flow_wall_s": t["assembly"] + t["setup"] + t["solve"] + t["gather"],
                                "wall_s": wall})
    # time step: each run against the next finer one, to t = 21 (the fracture's first beams;
    # later the finer steps break down in an avalanche); a run that does not finish in 300 s
    # (an unconverged post-breakdown avalanche) is recorded as such
    traces = {}
    for dt in (1.0, 0.5, 0.25, 0.125) if "well_dt" in parts else ():
        try:
            traces[dt] = well_trace(os.path.join(OUT, f"well_dt{dt}"), dt=dt, steps=WELL_DT_T)
        except subprocess.TimeoutExpired:
            traces[dt] = None
    dts = sorted(traces, reverse=True)
    for dt, finer in zip(dts, dts[1:]):
        a, b = traces[dt], traces[finer]
        row = {"dt": dt, "against_dt": finer, "error": float("nan"), "broken": -1,
               "broken_finer": -1, "wall_s": float("nan")}
        if a:
            row.update(broken=int(a[1]), wall_s=a[2])
        if b:
            row["broken_finer"] = int(b[1])
        if a and b:
            row["error"] = float(np.abs(a[0] - b[0]).max() / b[0].max())
        res["well_dt"].append(row)
    md = ["# fix hfrac/flow: pressure error against wall time", "",
          "Made by `./hfrac bench flow error`. Flow wall time = assembly + AMG setup + solve + gather "
          "(from the fix's end-of-run line); wall = the whole run.", "",
          "## Time step, against Theis (60 x 60 packing, r = 8 and 12, t = 4; annulus means)", "",
          table(res["theis_dt"], ["dt", "pores", "error", "flow_wall_s"]), "",
          "## Lattice resolution, against Theis (dt 0.025; disc radii scaled)", "",
          table(res["theis_resolution"], ["radius_scale", "pores", "error", "flow_wall_s"]), "",
          "## Linear solver tolerance, fracturing well (26 steps) against tol 1e-14", "",
          "error = largest well-pressure difference over the run / largest well pressure.", "",
          table(res["well_tol"], ["tol", "error", "broken", "broken_ref", "flow_wall_s", "wall_s"]), "",
          f"## Time step, fracturing well against the next finer step (same physical time, t = {WELL_DT_T})", "",
          "nan / -1: the run did not finish within 300 s.", "",
          table(res["well_dt"], ["dt", "against_dt", "error", "broken", "broken_finer", "wall_s"]), ""]
    return res, md


# ------------------------------------------------------------------------------------- perf


def lattice(nx, ny, ncracks, seed=1):
    """Regular triangular lattice (unit spacing) with its triangles, and ncracks horizontal
    cracks (bonds between two rows removed over a third of the width)."""
    h = math.sqrt(3) / 2
    j, i = np.mgrid[0:ny, 0:nx]
    xy = np.column_stack([(i + 0.5 * (j % 2)).ravel(), (j * h).ravel()]).astype(float)
    idx = lambda ii, jj: jj * nx + ii  # noqa: E731
    tris = []
    for jj in range(ny - 1):
        ii = np.arange(nx - 1)
        if jj % 2 == 0:
            tris.append(np.column_stack([idx(ii, jj), idx(ii + 1, jj), idx(ii, jj + 1)]))
            tris.append(np.column_stack([idx(ii, jj + 1), idx(ii + 1, jj + 1), idx(ii + 1, jj)]))
        else:
            tris.append(np.column_stack([idx(ii, jj), idx(ii + 1, jj), idx(ii + 1, jj + 1)]))
            tris.append(np.column_stack([idx(ii, jj + 1), idx(ii + 1, jj + 1), idx(ii, jj)]))
    tri = np.concatenate(tris)
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), axis=1)
    bonds = np.unique(e, axis=0)
    rng = np.random.default_rng(seed)
    row = j.ravel()
    col = xy[:, 0]
    cut = np.zeros(len(bonds), dtype=bool)
    for _ in range(ncracks):
        r0 = rng.integers(2, ny - 3)
        x0 = rng.uniform(0, 2 * nx / 3)
        a, b = bonds[:, 0], bonds[:, 1]
        between = (np.minimum(row[a], row[b]) == r0) & (np.maximum(row[a], row[b]) == r0 + 1)
        cut |= between & (col[a] >= x0) & (col[a] <= x0 + nx / 3)
    box = (-1.0, nx + 1.0, -1.0, ny * h + 1.0)
    net = Network(xy, np.full(len(xy), 0.5), bonds[~cut], box, (False, False), tri)
    return net, int(cut.sum())


def perf_case(npores, np_):
    n = int(round(math.sqrt(npores / 2))) + 1
    wd = os.path.join(OUT, f"perf_{npores:.0e}")
    data = os.path.join(wd, "lattice.data")
    os.makedirs(wd, exist_ok=True)
    meta = os.path.join(wd, "meta.json")
    if not os.path.exists(meta):
        net, ncut = lattice(n, n, ncracks=max(2, n // 20))
        write_data(data, net)
        write_triangles(data + ".triangles", net)
        json.dump({"pores": len(net.triangles), "broken": ncut, "discs": net.n}, open(meta, "w"))
    m = json.load(open(meta))
    steps = 5
    rwd = os.path.join(wd, f"np{np_}")
    text = verify.header(data) + f"""timestep 0.1
fix flow all hfrac/flow lambda 1 porosity 0.1 kmatrix 1e-12 aperture 0.01 tol 1e-8 &
    source {n / 2} {n * 0.43} 1.0 pores {data}.triangles
variable it equal f_flow[8]
fix out all print 1 "${{it}}" file iters.txt screen no
run {steps}
"""
    t0 = time.perf_counter()
    verify.run(rwd, text, np_)
    wall = time.perf_counter() - t0
    t = flow_times(os.path.join(rwd, "log.lammps"))
    its = np.loadtxt(os.path.join(rwd, "iters.txt"), comments="#").reshape(-1)[1:]    # [0]: setup
    per_step = (t["assembly"] + t["setup"] + t["solve"] + t["gather"]) / steps
    return {"pores": m["pores"], "broken": m["broken"], "ranks": np_, "per_step_s": per_step,
            "per_step_per_Mpore_s": per_step / (m["pores"] / 1e6),
            "assembly_s": t["assembly"] / steps, "amg_setup_s": t["setup"] / t["setups"],
            "setups": t["setups"], "solve_s": t["solve"] / steps, "gather_s": t["gather"] / steps,
            "amg_iterations": float(its.mean()), "run_wall_s": wall}


def perf(args):
    rows = []
    for size in args.sizes:
        for np_ in (1, 2):
            rows.append(perf_case(int(float(size)), np_))
            print(rows[-1], flush=True)
    md = ["# fix hfrac/flow: time per step", "",
          "Made by `./hfrac bench flow perf`. Regular triangular lattice with horizontal cracks "
          "(broken bonds, aperture 0.01, kmatrix 1e-12: fracture/matrix conductance ratio about "
          "8e4), point injection, 5 backward-Euler steps at PCG tol 1e-8. per step = assembly + "
          "AMG setup + Krylov solve + gather, averaged over the steps (the AMG hierarchy is built "
          "once and reused); run wall includes reading the data and building the lattice.", "",
          table(rows, ["pores", "broken", "ranks", "per_step_s", "per_step_per_Mpore_s", "assembly_s",
                       "amg_setup_s", "solve_s", "gather_s", "amg_iterations", "run_wall_s"]), ""]
    return rows, md


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["error", "perf"])
    ap.add_argument("--sizes", nargs="+", default=["1e4", "1e5", "1e6"])
    ap.add_argument("--parts", nargs="+", default=PARTS, choices=PARTS, help="error: what to (re)run")
    a = ap.parse_args(argv)
    os.makedirs(OUT, exist_ok=True)
    os.makedirs(RESULTS, exist_ok=True)
    res, md = (error if a.what == "error" else perf)(a)
    print("\n".join(md))
    with open(os.path.join(RESULTS, f"flow_{a.what}.json"), "w") as f:
        json.dump(res, f, indent=1)
    with open(os.path.join(RESULTS, f"flow_{a.what}.md"), "w") as f:
        f.write("\n".join(md))


if __name__ == "__main__":
    main()
