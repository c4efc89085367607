#!/usr/bin/env python3
"""Benchmarks of fix hfrac/relax (issue 3). Prints tables; writes bench/results/{error,scaling}.{md,json} and error_vs_time.png
(runs go to bench/out/, not kept).

  ./hfrac bench relax error     error against run time: tolerance, load step and method on the tension test
  ./hfrac bench relax scaling   time per relaxation and per broken beam against system size, serial and
                                2 ranks, with FIRE and LAMMPS's own minimize cg (positions only) as baselines

Errors are against a tight reference run (tol 1e-10, load step 5e-6) of the same sample: peak stress,
strain at peak (relative) and broken beams at peak (absolute difference).
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(TOP, "python"))
INPUT = os.path.join(TOP, "examples", "uniaxial", "in.uniaxial")
OUT = os.path.join(HERE, "out")            # the runs (ignored by git)
RESULTS = os.path.join(HERE, "results")    # the tables and figures (kept)


def lmp_run(workdir, variables, np_=1, extra=None):
    os.makedirs(workdir, exist_ok=True)
    cmd = ["lmp", "-in", INPUT, "-log", os.path.join(workdir, "log.lammps"), "-screen", "none"]
    for k, v in {"potdir": os.path.join(TOP, "potentials"), "out": workdir, **variables}.items():
        cmd += ["-var", k, str(v)]
    if np_ > 1:
        cmd = ["mpirun", "-np", str(np_), "--oversubscribe"] + cmd
    t = time.perf_counter()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t


def peak(workdir):
    s = np.loadtxt(os.path.join(workdir, "stress_strain.csv"), delimiter=",", skiprows=1)
    i = int(np.argmax(s[:, 3]))
    return {"peak_stress": s[i, 3], "strain_at_peak": s[i, 1], "broken_at_peak": int(s[i, 4]),
            "broken_total": int(s[-1, 4])}


def sample(name, width, height, seed=1):
    from hfrac import write_data
    from hfrac.packing import pack
    path = os.path.join(OUT, f"{name}.data")
    if not os.path.exists(path):
        write_data(path, pack(width, height, seed=seed))
    return path


def error(args):
    data = sample("tension_50x100", 50, 100)
    ref_dir = os.path.join(OUT, "error", "reference")
    wall = lmp_run(ref_dir, {"data": data, "tol": 1e-10, "de": 5e-6, "steps": 2000})
    ref = peak(ref_dir)
    ref["wall_time_s"] = wall
    cases = [("tol", t, {"tol": t, "de": 2e-5}) for t in (1e-2, 1e-3, 1e-4, 1e-6, 1e-8)]
    cases += [("load step", d, {"tol": 1e-6, "de": d}) for d in (1e-4, 5e-5, 2e-5, 1e-5)]
    small = sample("tension_20x40", 20, 40, seed=2)
    sref_dir = os.path.join(OUT, "error", "reference_small")
    swall = lmp_run(sref_dir, {"data": small, "tol": 1e-10, "de": 2e-5})
    sref = peak(sref_dir)
    rows = []
    for kind, value, var in cases:
        d = os.path.join(OUT, "error", f"{kind.replace(' ', '_')}_{value:g}")
        w = lmp_run(d, {"data": data, "steps": 2000, **var})
        rows.append(row(kind, value, "50x100", w, peak(d), ref))
    for m in ("newton", "fire", "cg"):
        d = os.path.join(OUT, "error", f"method_{m}")
        w = lmp_run(d, {"data": small, "tol": 1e-4, "de": 2e-5, "method": m})
        rows.append(row("method (tol 1e-4)", m, "20x40", w, peak(d), sref))
    table = ["| knob | value | sample | wall time (s) | peak stress error | strain-at-peak error | "
             "broken-at-peak difference |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        table.append(f"| {r['knob']} | {r['value']} | {r['sample']} | {r['wall_time_s']:.2f} | "
                     f"{r['peak_stress_error']:.2e} | {r['strain_at_peak_error']:.2e} | "
                     f"{r['broken_at_peak_diff']} |")
    table.append(f"\nReference runs (tol 1e-10): 50x100 with load step 5e-6 took {wall:.1f} s, "
                 f"20x40 with load step 2e-5 took {swall:.1f} s.")
    write("error", {"reference": ref, "reference_small": sref, "rows": rows}, table)
    plot_error(rows)


def row(kind, value, name, wall, got, ref):
    return {"knob": kind, "value": value, "sample": name, "wall_time_s": wall,
            "peak_stress_error": abs(got["peak_stress"] / ref["peak_stress"] - 1),
            "strain_at_peak_error": abs(got["strain_at_peak"] / ref["strain_at_peak"] - 1),
            "broken_at_peak_diff": got["broken_at_peak"] - ref["broken_at_peak"]}


def plot_error(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for kind, mk in (("tol", "o-"), ("load step", "s-")):
        r = [x for x in rows if x["knob"] == kind]
        ax.loglog([x["wall_time_s"] for x in r], [max(x["peak_stress_error"], 1e-12) for x in r], mk,
                  label=kind)
        for x in r:
            ax.annotate(f"{x['value']:g}", (x["wall_time_s"], max(x["peak_stress_error"], 1e-12)), fontsize=7)
    ax.set_xlabel("wall time (s), one core")
    ax.set_ylabel("relative error of the peak stress")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, "error_vs_time.png"), dpi=120)


def scaling(args):
    sizes = {"1e3": (20, 40), "1e4": (70, 140), "1e5": (220, 440)}
    rows = []
    for name in args.sizes:
        w, h = sizes[name]
        data = sample(f"scaling_{name}", w, h)
        n = int(open(data).read().split("\n")[2].split()[0])
        for np_ in (1, 2):
            d = os.path.join(OUT, "scaling", f"{name}_np{np_}")
            # two load steps of tension: setup relaxation and one increment, no breaking
            wall = lmp_run(d, {"data": data, "steps": 2, "tol": 1e-6}, np_)
            rows.append({"size": name, "discs": n, "ranks": np_, "what": "newton, 2 load steps",
                         "wall_time_s": wall, "timing": timing(d)})
    write("scaling", {"rows": rows},
          ["| discs | ranks | what | wall time (s) | forces / assembly / solves / updates (s) |",
           "|---|---|---|---|---|"] +
          [f"| {r['discs']} | {r['ranks']} | {r['what']} | {r['wall_time_s']:.2f} | {r['timing']} |" for r in rows])


def timing(d):
    for line in open(os.path.join(d, "log.lammps")):
        if line.startswith("fix hfrac/relax:"):
            return line.split(";")[1].strip()
    return ""


def write(name, obj, table):
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, f"{name}.json"), "w") as f:
        json.dump(obj, f, indent=1)
    with open(os.path.join(RESULTS, f"{name}.md"), "w") as f:
        f.write("\n".join(table) + "\n")
    print("\n".join(table))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("error", "scaling"))
    ap.add_argument("--sizes", nargs="+", default=["1e3", "1e4"])
    a = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    {"error": error, "scaling": scaling}[a.what](a)
