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

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(TOP, "python"))
from hfrac.run import lmp  # noqa: E402

INPUT = os.path.join(TOP, "examples", "uniaxial", "in.uniaxial")
OUT = os.path.join(HERE, "out")            # the runs (ignored by git)
RESULTS = os.path.join(HERE, "results")    # the tables and figures (kept)


REUSE = False    # --reuse: keep runs whose log is complete


def complete(log):
    return REUSE and os.path.exists(log) and "Total wall time" in open(log).read()


def lmp_run(workdir, variables, np_=1):
    os.makedirs(workdir, exist_ok=True)
    if complete(os.path.join(workdir, "log.lammps")):
        return float("nan")
    args = ["-in", INPUT, "-log", os.path.join(workdir, "log.lammps"), "-screen", "none"]
    for k, v in {"potdir": os.path.join(TOP, "potentials"), "out": workdir, **variables}.items():
        args += ["-var", k, str(v)]
    p, wall = lmp(args, workdir, np_)
    if p.returncode != 0:
        raise RuntimeError(f"lmp failed in {workdir}:\n{p.stdout[-2000:]}{p.stderr[-1000:]}")
    return wall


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
    # the reference cuts every load step back to the load of its first break (rewind), so its
    # peak is not sampled on the strain grid
    ref_dir = os.path.join(OUT, "error", "reference_rewind")
    wall = lmp_run(ref_dir, {"data": data, "tol": 1e-10, "de": 5e-6, "steps": 2000,
                             "rewind": "yes"})
    ref = peak(ref_dir)
    ref["wall_time_s"] = wall
    # Each knob's own error. The tolerance rows use rewind (load step 1e-4), so that the load
    # step's sampling of the peak (about one step) does not hide the tolerance's effect. The
    # fixed load steps are not multiples of each other: steps that are (1e-4, 5e-5, 2e-5)
    # all sample the same strains and so show the same error.
    cases = [("tol (rewind, load step 1e-4)", t, {"tol": t, "de": 1e-4, "rewind": "yes"})
             for t in (1e-2, 1e-3, 1e-4, 1e-6, 1e-8)]
    cases += [("load step", d, {"tol": 1e-6, "de": d}) for d in (1.1e-4, 7e-5, 3.7e-5, 2e-5, 1.3e-5)]
    cases += [("load step, rewind", d, {"tol": 1e-6, "de": d, "rewind": "yes"})
              for d in (2e-4, 1e-4, 5e-5, 2e-5)]
    small = sample("tension_20x40", 20, 40, seed=2)
    sref_dir = os.path.join(OUT, "error", "reference_small")
    swall = lmp_run(sref_dir, {"data": small, "tol": 1e-10, "de": 2e-5})
    sref = peak(sref_dir)
    rows = []
    for kind, value, var in cases:
        d = os.path.join(OUT, "error", f"{kind.replace(' ', '_').replace(',', '')}_{value:g}")
        w = lmp_run(d, {"data": data, "steps": 2000, **var})
        rows.append(row(kind, value, "50x100", w, peak(d), ref))
    for m in ("newton", "fire", "cg"):
        d = os.path.join(OUT, "error", f"method_{m}")
        # the force-only methods need far more iterations than Newton's 100 (before fix
        # hfrac/relax refused to break from unconverged states, these rows stopped there)
        w = lmp_run(d, {"data": small, "tol": 1e-4, "de": 2e-5, "method": m,
                        "maxiter": 100 if m == "newton" else 1000000})
        rows.append(row("method (tol 1e-4)", m, "20x40", w, peak(d), sref))
    table = ["| knob | value | sample | wall time (s) | peak stress error | strain-at-peak error | "
             "broken-at-peak difference | broken-at-50%-drop difference |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        table.append(f"| {r['knob']} | {r['value']} | {r['sample']} | {r['wall_time_s']:.2f} | "
                     f"{r['peak_stress_error']:.2e} | {r['strain_at_peak_error']:.2e} | "
                     f"{r['broken_at_peak_diff']} | {r['broken_total_diff']} |")
    table.append(f"\nReference runs (tol 1e-10): 50x100 with load step 5e-6 and rewind took {wall:.1f} s, "
                 f"20x40 with load step 2e-5 took {swall:.1f} s.")
    write("error", {"reference": ref, "reference_small": sref, "rows": rows}, table)
    plot_error(rows)


def row(kind, value, name, wall, got, ref):
    return {"knob": kind, "value": value, "sample": name, "wall_time_s": wall,
            "peak_stress_error": abs(got["peak_stress"] / ref["peak_stress"] - 1),
            "strain_at_peak_error": abs(got["strain_at_peak"] / ref["strain_at_peak"] - 1),
            "broken_at_peak_diff": got["broken_at_peak"] - ref["broken_at_peak"],
            "broken_total_diff": got["broken_total"] - ref["broken_total"]}


def plot_error(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for kind, mk in (("tol (rewind, load step 1e-4)", "o-"), ("load step", "s-"),
                     ("load step, rewind", "^-")):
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


# the 2d disc-network settings of examples/uniaxial/in.uniaxial, for the baseline inputs
SETUP_2D = """
dimension 2
units lj
atom_style bpm/sphere
boundary s s p
comm_modify vel yes cutoff 4.5
newton on off
special_bonds lj 0 1 1 coul 1 1 1
neighbor 0.3 bin
"""

MINCG = SETUP_2D + """neigh_modify every 1 delay 0 check yes
bond_style hfrac/beam
pair_style hfrac/contact
read_data {data}
pair_coeff * * 1.0
variable seed index 1
include {pot}/huang2013.hfrac
variable ylo equal bound(all,ymin)
variable yhi equal bound(all,ymax)
region rbot block INF INF INF $(v_ylo+2.0) INF INF
region rtop block INF INF $(v_yhi-2.0) INF INF INF
group bottom region rbot
group top region rtop
group bands union bottom top
run 0 post no
displace_atoms top move 0 $({de}*0.5*(v_yhi-v_ylo)) 0 units box
displace_atoms bottom move 0 $(-{de}*0.5*(v_yhi-v_ylo)) 0 units box
fix hold bands setforce 0 0 0
min_style cg
minimize 0 {ftol} 1000000 10000000
"""


def relax_time(d):
    """Wall time fix hfrac/relax spent in a run (the sum of its timing line)."""
    import re
    for line in open(os.path.join(d, "log.lammps")):
        if line.startswith("fix hfrac/relax:"):
            return sum(float(v) for v in re.findall(r"([0-9.]+) s", line))
    raise RuntimeError(f"no timing line in {d}/log.lammps")


def per_step(d0, d1, data, var, np_=1):
    """Relaxation wall time of one load step: runs of 1 and 11 load steps (each with its setup
    relaxation), difference of the fix's own timing / 10, so that start-up and output do not count."""
    lmp_run(d0, {"data": data, "steps": 1, **var}, np_)
    lmp_run(d1, {"data": data, "steps": 11, **var}, np_)
    return (relax_time(d1) - relax_time(d0)) / 10


def scaling(args):
    sizes = {"1e3": (20, 40), "1e4": (70, 140), "1e5": (220, 440)}
    rows = []
    tol, de = 1e-6, 2e-5
    for name in args.sizes:
        w, h = sizes[name]
        data = sample(f"scaling_{name}", w, h)
        n = int(open(data).read().split("\n")[2].split()[0])
        base = os.path.join(OUT, "scaling", name)
        r = {"size": name, "discs": n}
        for np_ in (1, 2):
            r[f"newton_np{np_}"] = per_step(base + f"_n{np_}a", base + f"_n{np_}b", data,
                                            {"tol": tol, "de": de, "break": "no"}, np_)
        if name != "1e5" or args.mincg1e5:
            if name != "1e5":
                r["fire_np1"] = per_step(base + "_fa", base + "_fb", data,
                                         {"tol": tol, "de": de, "method": "fire",
                                          "maxiter": 1000000})
            # LAMMPS minimize cg on positions only, to a 2-norm force below tol * f_ref
            d = base + "_mincg"
            os.makedirs(d, exist_ok=True)
            inp = os.path.join(d, "in.mincg")
            open(inp, "w").write(MINCG.format(data=data, pot=os.path.join(TOP, "potentials"),
                                              de=de, ftol=tol * 0.003))
            if not complete(os.path.join(d, "log.lammps")):
                subprocess.run(["lmp", "-in", inp, "-log", os.path.join(d, "log.lammps"),
                                "-screen", "none"], check=True)
            r["mincg_np1"] = [float(l.split()[3]) for l in open(os.path.join(d, "log.lammps"))
                              if l.startswith("Loop time of")][-1]
        # per removed beam: a tension run stopped after the first NBREAK removals, timed by the
        # fix itself (the scan for the worst beam, its removal and the relaxation after it)
        r["per_break_np1"] = per_break(base + "_break", data, tol, de)
        rows.append(r)
    keys = [k for k in rows[0] if k not in ("size", "discs")]
    table = ["| discs | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    for r in rows:
        table.append(f"| {r['discs']} | " + " | ".join(f"{r.get(k, float('nan')):.3g}" for k in keys) + " |")
    if len(rows) > 1:
        ns = np.array([r["discs"] for r in rows], float)
        ts = np.array([r["newton_np1"] for r in rows], float)
        table.append(f"\nFitted exponent of the Newton time per load step against discs: "
                     f"{np.polyfit(np.log(ns), np.log(ts), 1)[0]:.2f}")
    for r in rows:
        if "fire_np1" in r:
            table.append(f"{r['discs']} discs: FIRE / Newton = {r['fire_np1'] / r['newton_np1']:.1f}, "
                         f"minimize cg (positions only) / Newton = {r['mincg_np1'] / r['newton_np1']:.1f}")
    for r in rows:
        if "mincg_np1" in r:
            table.append(f"{r['discs']} discs: minimize cg (one load step, positions only) / "
                         f"Newton per removed beam = {r['mincg_np1'] / r['per_break_np1']:.1f}")
    table.append("Times in seconds on this machine: one load step (strain increment 2e-5) relaxed "
                 "to tol 1e-6 (fix hfrac/relax's own timing; minimize cg: its loop time, to a "
                 "2-norm force below tol f_ref, positions only, rotations held); per_break: "
                 f"time per removed beam over the first {NBREAK} removals of a tension run (the "
                 "fix's own timing of the scan for the worst beam, the removal and the relaxation "
                 "after it).")
    write("scaling", {"rows": rows}, table)


NBREAK = 20


def per_break(d, data, tol, de):
    """Relaxation time per removed beam over the first NBREAK removals of a tension run."""
    os.makedirs(d, exist_ok=True)
    text = open(INPUT).read()
    marker = "log ${out}/breaks.txt\n"
    text = text.replace(marker, f"maxbreak {NBREAK} " + marker + "variable nbroken equal f_qs\n"
                        f"fix stopbreaks all halt 1 v_nbroken >= {NBREAK} error continue\n", 1)
    inp = os.path.join(d, "in.break")
    open(inp, "w").write(text)
    cmd = ["lmp", "-in", inp, "-log", os.path.join(d, "log.lammps"), "-screen", "none"]
    for k, v in {"potdir": os.path.join(TOP, "potentials"), "out": d, "data": data, "tol": tol,
                 "de": de, "steps": 2000}.items():
        cmd += ["-var", k, str(v)]
    subprocess.run(cmd, check=True)
    import re
    for line in open(os.path.join(d, "log.lammps")):    # the fix's own timing of removals
        m = re.match(r"fix hfrac/relax: (\d+) removals with their relaxations took ([0-9.]+) s", line)
        if m:
            return float(m.group(2)) / int(m.group(1))
    raise RuntimeError(f"no removal timing in {d}/log.lammps")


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
    ap.add_argument("--mincg1e5", action="store_true", help="also time minimize cg at 1e5 discs")
    ap.add_argument("--reuse", action="store_true", help="reuse complete runs in bench/out")
    a = ap.parse_args()
    REUSE = a.reuse
    os.makedirs(OUT, exist_ok=True)
    {"error": error, "scaling": scaling}[a.what](a)
