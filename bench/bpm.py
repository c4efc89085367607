#!/usr/bin/env python3
"""Side by side with the peer a LAMMPS user would pick today: the BPM package (bond_style
bpm/rotational with its damping, fix nve/bpm/sphere disc) pulling the same bonded network as the
HFRAC tension test, loaded slowly enough that halving the rate moves the peak stress by < 1 %.

    ./hfrac bench bpm        # writes bench/results/bpm.{md,json}

BPM's beams differ from eqs. 1-3 (uniform constants, a linear breaking criterion on forces and
torques), so the two peaks are not expected to agree: this compares the wall time to reach the
peak and a 50 % post-peak stress drop, each at its own converged setting, on one core.
Mapping: k_r = k_n = 1, k_s = k_s/k_n = 0.2, k_b = k_t = k_s d^2 / 6 with d = 1; critical
normal force k_n d eps_c, shear force k_s phi_c, bending torque k_b phi_c (the paper's means).
"""
import json
import os
import re
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from relax import OUT, SETUP_2D, sample, write  # noqa: E402

BPM = SETUP_2D + """read_data {data}
bond_style bpm/rotational break yes
pair_style hfrac/contact
pair_coeff * * 1.0
bond_coeff 1 1.0 0.2 0.0333 0.0333 0.003 0.001 1.0 0.000167 0.5 0.1 0.01 0.01
variable ylo equal bound(all,ymin)
variable yhi equal bound(all,ymax)
variable xlo equal bound(all,xmin)
variable xhi equal bound(all,xmax)
variable h0 equal v_yhi-v_ylo
variable area equal (v_xhi-v_xlo)*v_h0
region rbot block INF INF INF $(v_ylo+2.0) INF INF
region rtop block INF INF $(v_yhi-2.0) INF INF INF
group bottom region rbot
group top region rtop
group mobile subtract all bottom top
variable gap0 equal $(xcm(top,y)-xcm(bottom,y))
variable eyy equal (xcm(top,y)-xcm(bottom,y))/v_gap0-1
compute satom all stress/atom NULL virial
compute ssum all reduce sum c_satom[2]
variable syy equal c_ssum/v_area
timestep {dt}
variable vel equal 0.5*{rate}*v_h0
fix pulltop top move linear 0 ${{vel}} 0
fix pullbot bottom move linear 0 $(-v_vel) 0
fix integrate mobile nve/bpm/sphere disc
fix hist all vector {every} v_syy
variable drop equal (v_eyy>5e-4)*(max(f_hist)-v_syy)/(abs(max(f_hist))+1e-30)
fix stop all halt {every} v_drop > 0.5 error continue
fix out all print {every} "$(elapsed) $(cpu) $(v_eyy:%.8e) $(v_syy:%.8e)" file {out}/bpm.txt screen no
thermo {every}
run {steps}
"""


def bpm_run(data, rate, dt=0.05, tag=""):
    d = os.path.join(OUT, "bpm", f"rate_{rate:g}{tag}")
    os.makedirs(d, exist_ok=True)
    every = max(1, int(round(2e-6 / (rate * dt))))    # one sample per 2e-6 strain
    steps = int(round(3e-3 / (rate * dt)))             # up to 0.3 % strain
    inp = os.path.join(d, "in.bpm")
    open(inp, "w").write(BPM.format(data=data, dt=dt, rate=rate, every=every, steps=steps, out=d))
    log = os.path.join(d, "log.lammps")
    t = time.perf_counter()
    if not (REUSE and os.path.exists(log) and "Total wall time" in open(log).read()):
        subprocess.run(["lmp", "-in", inp, "-log", log, "-screen", "none"], check=True)
    wall = time.perf_counter() - t    # 0 for a reused run: the table uses its own cpu column
    s = np.loadtxt(os.path.join(d, "bpm.txt"), ndmin=2)
    i = int(np.argmax(s[:, 3]))
    return {"rate": rate, "peak_stress": s[i, 3], "strain_at_peak": s[i, 2],
            "time_to_peak_s": s[i, 1], "time_to_50pct_drop_s": s[-1, 1], "wall_s": wall,
            "dropped": bool(s[-1, 3] < 0.5 * s[i, 3])}


def hfrac_run(data):
    """The HFRAC tension test with its default settings, with a cpu column added."""
    d = os.path.join(OUT, "bpm", "hfrac")
    os.makedirs(d, exist_ok=True)
    text = open(os.path.join(TOP, "examples", "uniaxial", "in.uniaxial")).read()
    text = text.replace("thermo_style custom", f'fix cpu all print 1 "$(cpu) $(v_syy:%.8e)" file {d}/cpu.txt screen no\nthermo_style custom', 1)
    inp = os.path.join(d, "in.hfrac")
    open(inp, "w").write(text)
    subprocess.run(["lmp", "-in", inp, "-log", os.path.join(d, "log.lammps"), "-screen", "none",
                    "-var", "data", data, "-var", "out", d, "-var", "potdir",
                    os.path.join(TOP, "potentials")], check=True)
    s = np.loadtxt(os.path.join(d, "cpu.txt"), ndmin=2)
    i = int(np.argmax(s[:, 1]))
    return {"peak_stress": s[i, 1], "time_to_peak_s": s[i, 0], "time_to_50pct_drop_s": s[-1, 0]}


REUSE = False


def main():
    global REUSE
    REUSE = "--reuse" in sys.argv[1:]    # keep finished BPM runs in bench/out/bpm
    data = sample("tension_50x100", 50, 100)
    rows = []
    rate = 4e-6
    while True:
        rows.append(bpm_run(data, rate))
        if len(rows) > 1 and abs(rows[-1]["peak_stress"] / rows[-2]["peak_stress"] - 1) < 0.01:
            break
        if len(rows) >= 6:
            break
        rate /= 2
    ours = hfrac_run(data)
    change = abs(rows[-1]["peak_stress"] / rows[-2]["peak_stress"] - 1)
    converged = change < 0.01
    conv = rows[-2] if converged else rows[-1]
    table = ["| run | rate (strain/time) | peak stress | time to peak (s) | time to 50 % drop (s) |",
             "|---|---|---|---|---|"]
    for r in rows:
        table.append(f"| BPM | {r['rate']:g} | {r['peak_stress']:.4g} | {r['time_to_peak_s']:.2f} | "
                     f"{r['time_to_50pct_drop_s']:.2f}{'' if r['dropped'] else ' (no drop reached)'} |")
    table.append(f"| HFRAC (quasi-static, tol 1e-6) | - | {ours['peak_stress']:.4g} | "
                 f"{ours['time_to_peak_s']:.2f} | {ours['time_to_50pct_drop_s']:.2f} |")
    what = (f"the rate whose halving moves the peak by {100 * change:.1f} % (< 1 %)" if converged else
            f"the slowest rate run ({100 * change:.1f} % change at its halving: not yet converged)")
    table.append(f"\nBPM at {what}, {conv['rate']:g}, against HFRAC: "
                 f"time to peak {conv['time_to_peak_s'] / ours['time_to_peak_s']:.1f} x, "
                 f"to the 50 % drop {conv['time_to_50pct_drop_s'] / ours['time_to_50pct_drop_s']:.1f} x "
                 "(CPU seconds of one core).")
    write("bpm", {"bpm": rows, "hfrac": ours}, table)


if __name__ == "__main__":
    main()
