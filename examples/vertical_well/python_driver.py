#!/usr/bin/env python3
"""The vertical-well scene driven entirely from Python through the lammps module: the packing
from hfrac.packing, every LAMMPS command from here, the injection advanced one step at a time
with the stop decided in Python (the farthest broken beam from the well, read from fix
hfrac/relax's log), and the pattern measured by hfrac.fracture.

  ./hfrac python examples/vertical_well/python_driver.py [--width 60] [--seed 1] [--out DIR]

Runs the high case of vertical.py (the same inputs) and prints one line per step and the
pattern's measures at the end; writes DIR/result.json.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import vertical  # noqa: E402

from hfrac import fracture, packing, run as hrun  # noqa: E402
from hfrac.network import write_data  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--out", default=os.path.join(os.getcwd(), "python_driver"))
    a = ap.parse_args(argv)
    if a.steps < 1 or a.seed < 1 or not a.width > 2.0 * vertical.RW:
        ap.error(f"--steps and --seed must be at least 1, --width above the well's diameter "
                 f"{2.0 * vertical.RW:g}")
    out = os.path.abspath(a.out)
    os.makedirs(os.path.join(out, "frames"), exist_ok=True)
    w, c, rw = a.width, 0.5 * a.width, vertical.RW
    net = packing.pack(w, w, seed=a.seed, holes=[("circle", c, c, rw)])
    data = os.path.join(out, "well.data")
    write_data(data, net)
    packing.write_triangles(data + ".triangles", net)
    par = vertical.inputs(w, "high")
    rstop = 0.35 * w

    from lammps import lammps
    lmp = lammps(cmdargs=["-log", os.path.join(out, "log.lammps"), "-screen", "none"])
    pot = os.path.join(os.environ.get("LAMMPS_POTENTIALS", os.path.join(HERE, "..", "..", "potentials")),
                       "huang2013.hfrac")
    with open(pot) as f:
        bond_coeff = f.read().split("bond_coeff", 1)[1].split("\n")[0].replace("${seed}", str(a.seed))
    lmp.commands_string(hrun.header(data, cutoff=4.5, bond_coeff="bond_coeff" + bond_coeff) + f"""
timestep 0.5
variable d1 atom sqrt((x-{c + 0.4 * w})^2+(y-{c})^2)
variable d2 atom sqrt((x-{c - 0.4 * w})^2+(y-{c})^2)
variable near1 atom v_d1<2.5
variable near2 atom v_d2<2.5
group anchor variable near1
group roller variable near2
group mobile subtract all anchor
region well sphere {c} {c} 0 {rw + 1.0} side in
region notwell sphere {c} {c} 0 {0.45 * w} side out
fix flow all hfrac/flow lambda {par['lam']} porosity 0.1 kmatrix {par['km']} aperture {vertical.APERTURE} &
    fstore {par['fstore']} tol 1e-12 boundary well rate {par['q']} store {math.pi * rw * rw} &
    pores {data}.triangles force cell couple 1e-6 100 matrix no cavitation 0 loose open &
    dump 10 {out}/frames/pores
fix conf all hfrac/confine sxx {vertical.S_CONF} syy {vertical.S_CONF} pores {data}.triangles region notwell
fix qs mobile hfrac/relax tol 1e-8 maxiter 50 symmetry roller y loose free log {out}/breaks.txt
thermo 0
""")
    rows = []
    t0 = time.perf_counter()
    lmp.command("run 1")
    for step in range(1, a.steps + 1):
        if step > 1:
            lmp.command("run 1 pre no post no")
        t = lmp.extract_fix("flow", 0, 1, 0)
        pw = lmp.extract_fix("flow", 0, 1, 1)
        inj = lmp.extract_fix("flow", 0, 1, 2)
        stored = lmp.extract_fix("flow", 0, 1, 3)
        frac = lmp.extract_fix("flow", 0, 1, 4)
        nb = int(lmp.extract_fix("qs", 0, 1, 6))
        ncouple = int(lmp.extract_fix("flow", 0, 1, 13))
        br = fracture.read_breaks(os.path.join(out, "breaks.txt")) if nb else np.zeros((0, 9))
        r = float(np.hypot(br[:, 4] - c, br[:, 5] - c).max()) if len(br) else 0.0
        rows.append([t, pw, inj, stored, frac, nb, ncouple, r])
        print(f"step {step:4d}  time {t:7.2f}  wellbore pressure {pw:.4g}  broken beams {nb:4d}  "
              f"farthest break {r:5.1f}", flush=True)
        if r > rstop:
            break
    lmp.command("run 0 post yes")    # fix hfrac/flow writes its last frame, the fixes their summaries
    lmp.close()
    wall = time.perf_counter() - t0
    np.savetxt(os.path.join(out, "steps.txt"), np.array(rows))
    res = vertical.analyse(out, "high", w, a.seed, wall, par)
    # the fixes report each of the one-step runs: the times and coupling solves of all of them
    res.update(hrun.log_times(os.path.join(out, "log.lammps"), total=True))
    p = res["pattern"]
    print(f"{res['broken']} broken beams, radius {p['radius']:.1f}, {p['tips']} tips, "
          f"{p['branch_points']} branch points, breakdown pressure {res['pressures']['breakdown']:.3g}, "
          f"fluid efficiency {res['efficiency']['final']:.2f}; {os.path.join(out, 'result.json')}")
    with open(os.path.join(out, "result.json"), "w") as f:    # with the totals
        json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
