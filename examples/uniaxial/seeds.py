#!/usr/bin/env python3
"""Spread of the calibration results over seeds: runs run.py for packing and beam seeds 1..N and
writes seeds_<mode>.json and a markdown table (mean, sd, min, max beside the paper's values).

    ./hfrac python examples/uniaxial/seeds.py --mode tension --n 5 --out out/seeds
    ./hfrac python examples/uniaxial/seeds.py --mode tension --n 5 --rewind yes --de 1e-4

Options it does not know go to run.py.

--reuse takes the seeds whose run already finished (several can run side by side with run.py).
"""
import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import run as uniaxial  # noqa: E402

KEYS = ("E", "nu", "peak_stress", "strain_at_peak", "broken_at_peak", "wall_time_s")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", default="tension")
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--pot", default="huang2013")
    ap.add_argument("--out", default=os.path.join(HERE, "out", "seeds"))
    ap.add_argument("--reuse", action="store_true",
                    help="take the figures of runs that already wrote uniaxial.json")
    a, extra = ap.parse_known_args()    # other options go to run.py, e.g. --rewind yes --de 1e-4
    tag = "".join(x.lstrip("-") + "_" for x in extra)
    rows = []
    for s in range(1, a.n + 1):
        out = os.path.join(a.out, f"{a.mode}_{a.pot}_{tag}{s}")
        done = os.path.join(out, "uniaxial.json")
        if a.reuse and os.path.exists(done):
            rows.append(json.load(open(done)))
            continue
        rows.append(uniaxial.main(["--mode", a.mode, "--seed", str(s), "--packing-seed", str(s),
                                   "--pot", a.pot, "--out", out, "--no-plots"] + extra))
    paper = uniaxial.PAPER[a.mode]
    summary = {}
    lines = [f"| {a.mode} ({a.pot}{', ' + ' '.join(extra) if extra else ''}, {a.n} seeds) | mean | sd | min | max | paper |",
             "|---|---|---|---|---|---|"]
    for k in KEYS:
        v = np.array([r[k] for r in rows], dtype=float)
        summary[k] = {"mean": v.mean(), "sd": v.std(ddof=1) if len(v) > 1 else 0.0,
                      "min": v.min(), "max": v.max(), "values": v.tolist()}
        p = paper.get(k, "")
        lines.append(f"| {k} | {v.mean():.4g} | {summary[k]['sd']:.2g} | {v.min():.4g} | {v.max():.4g} | {p} |")
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, f"seeds_{a.mode}_{a.pot}{'_' + tag.rstrip('_') if tag else ''}.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
