#!/usr/bin/env python3
"""Error against resolution and run time of the coupled model on a pressurised crack (issue 11):
the cases of examples/crack/crack.py at several sizes. Prints tables; writes
bench/results/crack.{md,json} (runs go to bench/out/crack/, not kept).

  ./hfrac bench crack          Sneddon at a = 6, 12, 18 bond lengths (samples 20 a wide);
                               KGD in the toughness regime on 80 x 80 and 160 x 160; KGD at
                               K_m = 1 on 120 x 120. About 8 minutes.
  ./hfrac bench crack --quick  the two smaller Sneddon and KGD cases only (about 1 minute)
"""
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(TOP, "python"))
sys.path.insert(0, os.path.join(TOP, "examples", "crack"))
import crack  # noqa: E402
from hfrac.run import markdown_table  # noqa: E402

OUT = os.path.join(HERE, "out", "crack")
RESULTS = os.path.join(HERE, "results")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    os.makedirs(RESULTS, exist_ok=True)
    sned = []
    for r in ([6.0, 12.0] if a.quick else [6.0, 12.0, 18.0]):
        res = crack.sneddon(r, 20 * r, 1, os.path.join(OUT, f"sneddon_a{r:g}"))
        sned.append({"a": r, "bonds per half-length": res["bonds_per_half_length"],
                     "discs": res["discs"],
                     "centre opening error": res["centre_opening_ratio"] - 1,
                     "profile rms error": res["profile_rms_error"],
                     "volume error": res["volume_ratio"] - 1,
                     "wall (s)": res["wall_time_s"]})
        print(sned[-1], flush=True)
    kgd = []
    cases = [(4.0, 80.0, 20, None), (6.0, 160.0, 40, None)] + ([] if a.quick else [(5.0, 120.0, 30, 1.0)])
    for a0, width, steps, km in cases:
        res = crack.kgd(a0, width, 1, os.path.join(OUT, f"kgd_{width:g}_{km}"), crack.K_IC_GUIDED,
                        steps, km)
        row = {"sample": f"{width:g} x {width:g}", "K_m": res["K_m"],
               "bonds per wing at the end": res["bonds_per_half_length_end"],
               "L error, K vertex (K_Ic)": res["L_error_mean"],
               "p error, K vertex (K_Ic)": res["p_error_mean"],
               "L error, K vertex (K_prop)": res["L_error_mean_Kprop"],
               "p error, K vertex (K_prop)": res["p_error_mean_Kprop"],
               "L error, M vertex": res["L_error_mean_M"],
               "p error, M vertex": res["p_error_mean_M"],
               "wall (s)": res["wall_time_s"]}
        kgd.append(row)
        print(row, flush=True)
    md = ["# A pressurised crack: error against resolution and run time (`./hfrac bench crack`)", "",
          "One run each, one core, force cell; KGD with matrix no. Errors are ratios - 1 (KGD: the",
          "mean over the late half of the run). See examples/crack/README.md.", "",
          "## Sneddon", "", markdown_table(sned, list(sned[0].keys()), 3), "",
          "## KGD", "", markdown_table(kgd, list(kgd[0].keys()), 3), ""]
    text = "\n".join(md)
    print(text)
    with open(os.path.join(RESULTS, "crack.md"), "w") as f:
        f.write(text)
    with open(os.path.join(RESULTS, "crack.json"), "w") as f:
        json.dump({"sneddon": sned, "kgd": kgd}, f, indent=1)


if __name__ == "__main__":
    main()
