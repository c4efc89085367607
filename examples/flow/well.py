#!/usr/bin/env python3
"""Run examples/flow/in.well (the fracturing wellbore) and draw well.png: the pore pressure
with the broken bonds at the last step, and the wellbore pressure and broken bonds against time.

  ./hfrac python examples/flow/well.py [--out DIR] [--steps 60] [--png FILE (default DIR/well.png)]
"""
import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import verify  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(os.getcwd(), "well"))
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--png", default=None)
    a = ap.parse_args(argv)
    out = os.path.abspath(a.out)
    r = verify.balance(os.path.dirname(out), steps=a.steps, name=os.path.basename(out))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    P = verify.pores(os.path.join(out, f"pores.{a.steps}.pores"))
    T = np.loadtxt(os.path.join(out, f"pores.{a.steps}.throats"), comments="#")
    data = open(os.path.join(out, "disc.data")).read().split("Atoms")[1].split("Bonds")[0]
    atoms = np.array([[float(v) for v in l.split()] for l in data.splitlines()[1:] if l.strip()])
    xy = np.zeros((int(atoms[:, 0].max()) + 1, 2))
    xy[atoms[:, 0].astype(int)] = atoms[:, 5:7]
    br = T[T[:, 4] == 1]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.6))
    sc = ax[0].scatter(P[:, 0], P[:, 1], c=P[:, 2], s=4, cmap="viridis")
    ax[0].add_collection(LineCollection(xy[br[:, :2].astype(int)], colors="red", linewidths=2.5,
                                        label="broken bonds"))
    ax[0].set_aspect("equal")
    ax[0].set_title(f"pore pressure at step {a.steps}, {len(br)} broken bonds (red)")
    fig.colorbar(sc, ax=ax[0], label="p / E")
    t = np.arange(1, len(r["p_well"]) + 1)
    ax[1].plot(t, r["p_well"], "b-o", ms=3)
    ax[1].set_xlabel("time")
    ax[1].set_ylabel("wellbore pressure p / E", color="b")
    rows = verify.printed(os.path.join(out, "balance.txt"))[1:]
    ax2 = ax[1].twinx()
    ax2.step(t, rows[:, 2], "r-", where="post")
    ax2.set_ylabel("broken bonds", color="r")
    ax[1].set_title(f"mass-balance error per step <= {r['max_step_error']:.1e}")
    fig.tight_layout()
    fig.savefig(a.png or os.path.join(out, "well.png"), dpi=110)
    print(f"{r['broken']} broken bonds, wellbore pressure up to {r['p_well_max']:.3g}, "
          f"mass-balance error <= {r['max_step_error']:.2g}; {a.png or os.path.join(out, 'well.png')}")


if __name__ == "__main__":
    main()
