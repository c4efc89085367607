#!/usr/bin/env python3
"""The hydro-mechanical coupling of fix hfrac/flow and fix hfrac/relax against the time step
(issue 10). Prints tables; writes bench/results/coupling.{md,json} (runs go to bench/out/coupling/,
not kept).

  ./hfrac bench coupling       examples/flow/in.well (a wellbore fed at a rate fractures a
                               confined sample) on packings 3, 5 and 6 to the same physical time
                               T for dt = 1 ... 1/32 (5 halvings), with the coupling iterated
                               (default, with in.well's cavitation floor) and staggered
                               (couple no, no floor: the paper's scheme); then at dt 1 and 1/4 the
                               coupling tolerance, resolve no, newton no and fracture storage
                               0 and 0.1. Quantities at whole times: wellbore pressure, broken
                               beams, fracture length (sum of the broken beams' lengths); errors
                               against the run at dt 1/32 of the same packing and scheme.
"""
import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(TOP, "python"))
from hfrac import run as hrun  # noqa: E402
from hfrac.run import markdown_table  # noqa: E402
from hfrac.packing import main as packing_main  # noqa: E402

OUT = os.path.join(HERE, "out", "coupling")
RESULTS = os.path.join(HERE, "results")
IN_WELL = os.path.join(TOP, "examples", "flow", "in.well")
T = 24                      # physical time of every run (in.well's dt 1: 24 steps)
DTS = [1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125]
SEEDS = [3, 5, 6]


def table(rows, cols):
    return markdown_table(rows, cols, 3)


def packing(seed):
    wd = os.path.join(OUT, f"pack{seed}")
    os.makedirs(wd, exist_ok=True)
    data = os.path.join(wd, "disc.data")
    if not os.path.exists(data):
        packing_main(["--width", "30", "--height", "30", "--circle", "15", "15", "2",
                      "--seed", str(seed), "--out", data])
    # reference bond lengths by tag pair, for the fracture length
    lines = open(data).read().splitlines()
    xy, bonds, sec = {}, {}, None
    for ln in lines:
        w = ln.split()
        if not w:
            continue
        if w[0] in ("Atoms", "Bonds", "Velocities"):
            sec = w[0]
            continue
        if sec == "Atoms" and len(w) >= 7:
            xy[int(w[0])] = (float(w[4]), float(w[5]))
        elif sec == "Bonds" and len(w) == 4:
            a, b = sorted((int(w[2]), int(w[3])))
            bonds[(a, b)] = None
    for a, b in bonds:
        bonds[(a, b)] = float(np.hypot(xy[a][0] - xy[b][0], xy[a][1] - xy[b][1]))
    return data, bonds


def well_run(name, seed, dt, opts=""):
    """in.well on this packing to time T; the wellbore pressure, broken beams and fracture
    length at t = 1 .. T, the largest balance error with the geometry, coupling solves and the
    wall time. A run that stops with an error is returned with its message."""
    data, lengths = packing(seed)
    wd = os.path.join(OUT, name)
    os.makedirs(wd, exist_ok=True)
    steps = int(round(T / dt))
    args = ["-in", IN_WELL, "-log", "log.lammps", "-var", "data", data, "-var", "steps",
            str(steps), "-var", "dt", repr(dt)]
    for kv in opts.split(","):
        if kv:
            k, v = kv.split("=")
            args += ["-var", k, v]
    p, wall = hrun.lmp(args, wd, timeout=1800)
    err = [ln for ln in (p.stdout + p.stderr).splitlines() if ln.startswith("ERROR")]
    row = {"name": name, "seed": seed, "dt": dt, "opts": opts or "default", "wall_s": wall,
           "error": err[0][:160] if err else ""}
    if err:
        return row
    rows = np.loadtxt(os.path.join(wd, "balance.txt"), comments="#", ndmin=2)[1:]
    stride = int(round(1 / dt))
    breaks = [ln.split() for ln in open(os.path.join(wd, "breaks.txt")).read().splitlines()[1:]]
    # length broken by each whole time (the step of a break is in column 0)
    step_len = np.zeros(steps + 1)
    for b in breaks:
        s = int(b[0])
        step_len[min(max(s, 0), steps)] += lengths[tuple(sorted((int(b[1]), int(b[2]))))]
    cum = np.cumsum(step_len)
    row.update(p_well=rows[stride - 1::stride, 0].tolist(),
               broken=rows[stride - 1::stride, 2].tolist(),
               length=cum[stride::stride].tolist(),
               geo_error=float(rows[:, 6].max()), couple_solves=int(rows[:, 7].sum()))
    return row


def compare(a, ref):
    """Errors of run a against ref: wellbore pressure (largest difference over the whole times
    / largest pressure), broken beams and fracture length at T (relative)."""
    if a.get("error") or ref.get("error"):
        return {"e_p": float("nan"), "e_p_smooth": float("nan"), "e_broken": float("nan"),
                "e_length": float("nan")}
    pa, pr = np.array(a["p_well"]), np.array(ref["p_well"])
    # the smooth part: whole times t >= 3 before the reference breaks a beam after t = 2 (the
    # confinement breaks its wall beams in the first two steps)
    nb = np.array(ref["broken"])
    smooth = np.arange(len(nb)) >= 2
    smooth &= np.cumsum(nb != nb[1]) == 0
    e_s = float(np.abs(pa - pr)[smooth].max() / np.abs(pr).max()) if smooth.any() else float("nan")
    return {"e_p": float(np.abs(pa - pr).max() / np.abs(pr).max()), "e_p_smooth": e_s,
            "e_broken": float(abs(a["broken"][-1] - ref["broken"][-1]) / max(ref["broken"][-1], 1)),
            "e_length": float(abs(a["length"][-1] - ref["length"][-1]) / max(ref["length"][-1], 1e-300))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=SEEDS)
    ap.add_argument("--dts", type=float, nargs="+", default=DTS, help="time steps, finest last")
    args = ap.parse_args(argv)
    DTS[:] = args.dts
    os.makedirs(RESULTS, exist_ok=True)
    res = {"T": T, "dts": DTS, "seeds": args.seeds, "runs": [], "dt_rows": [], "variant_rows": []}
    runs = {}
    # coupled: in.well as it is (with its cavitation floor); staggered: the paper's scheme (no floor)
    for scheme, opts in (("coupled", ""), ("staggered", "couple=no,cav=no")):
        for seed in args.seeds:
            for dt in DTS:
                r = well_run(f"{scheme}_s{seed}_dt{dt}", seed, dt, opts)
                runs[(scheme, seed, dt)] = r
                res["runs"].append(r)
                print(f"{scheme} seed {seed} dt {dt}: {r['wall_s']:.1f} s {r['error'] or ''}", flush=True)
    for scheme in ("coupled", "staggered"):
        for seed in args.seeds:
            ref = runs[(scheme, seed, DTS[-1])]
            prev = None
            for dt in DTS[:-1]:
                r = runs[(scheme, seed, dt)]
                e = compare(r, ref)
                row = {"scheme": scheme, "seed": seed, "dt": dt, **e, "order_p": float("nan"),
                       "broken_T": int(r["broken"][-1]) if not r["error"] else -1,
                       "broken_ref": int(ref["broken"][-1]) if not ref["error"] else -1,
                       "geo_error": r.get("geo_error", float("nan")),
                       "couple_solves": r.get("couple_solves", 0), "wall_s": r["wall_s"],
                       "stopped": "yes" if r["error"] else ""}
                if prev is not None and prev["e_p"] > 0 and e["e_p"] > 0:
                    row["order_p"] = float(np.log2(prev["e_p"] / e["e_p"]))
                row["order_smooth"] = float("nan")
                if prev is not None and prev["e_p_smooth"] > 0 and e["e_p_smooth"] > 0:
                    row["order_smooth"] = float(np.log2(prev["e_p_smooth"] / e["e_p_smooth"]))
                res["dt_rows"].append(row)
                prev = e
    # variants at dt 1 and 1/4 against the coupled run at the finest dt of the same packing
    variants = [("couple tol 1e-4", "couple=1e-4 50"), ("couple tol 1e-8", "couple=1e-8 50"),
                ("resolve no", "resolve=no"), ("fstore 0", "fstore=0"), ("fstore 0.1", "fstore=0.1")]
    for label, opts in variants:
        for seed in args.seeds:
            ref = runs[("coupled", seed, DTS[-1])]
            if "fstore" in opts:    # another physics: against its own fine run
                ref = well_run(f"{opts.replace('=', '')}_s{seed}_dt{DTS[-1]}", seed, DTS[-1], opts)
            for dt in (1.0, 0.25):
                r = well_run(f"{opts.replace('=', '').replace(' ', '_')}_s{seed}_dt{dt}", seed, dt, opts)
                res["runs"].append(r)
                e = compare(r, ref)
                res["variant_rows"].append({"variant": label, "seed": seed, "dt": dt, **e,
                                            "geo_error": r.get("geo_error", float("nan")),
                                            "couple_solves": r.get("couple_solves", 0),
                                            "wall_s": r["wall_s"], "stopped": "yes" if r["error"] else ""})
                print(f"{label} seed {seed} dt {dt}: {r['wall_s']:.1f} s {r['error'] or ''}", flush=True)
    cols = ["scheme", "seed", "dt", "e_p", "order_p", "e_p_smooth", "order_smooth", "e_broken", "e_length", "broken_T",
            "broken_ref", "geo_error", "couple_solves", "wall_s", "stopped"]
    vcols = ["variant", "seed", "dt", "e_p", "e_p_smooth", "e_broken", "e_length", "geo_error", "couple_solves",
             "wall_s", "stopped"]
    stops = [f"- {r['name']}: {r['error']}" for r in res["runs"] if r["error"]]
    md = ["# Coupling of flow and relaxation against the time step", "",
          f"Made by `./hfrac bench coupling`: examples/flow/in.well on packings {args.seeds} to "
          f"t = {T}. e_p = largest wellbore-pressure difference at whole times / largest wellbore "
          "pressure, e_broken and e_length = relative difference of the broken beams and of their "
          f"total length at t = {T}, each against the run at dt {DTS[-1]} of the same packing and "
          "scheme (nan: one of the two stopped with an error). e_p_smooth = the same over the "
          "whole times from t = 3 until the reference breaks a beam after t = 2 (before that the "
          "confinement breaks wall beams). order = log2 of the ratio of the error to that of the "
          "next coarser dt. geo_error = largest per-step balance with the "
          "geometry (f_flow[15]). wall_s = whole run, one core.", "",
          "## Time step", "", table(res["dt_rows"], cols), "",
          f"## Variants (dt 1 and 1/4) against the coupled run at dt {DTS[-1]}", "",
          f"fstore rows are against their own run at dt {DTS[-1]} (another physics).", "",
          table(res["variant_rows"], vcols), "", "## Runs that stopped", ""] + (stops or ["none"]) + [""]
    open(os.path.join(RESULTS, "coupling.json"), "w").write(json.dumps(res, indent=1))
    open(os.path.join(RESULTS, "coupling.md"), "w").write("\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
