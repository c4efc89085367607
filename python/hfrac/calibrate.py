"""Calibration of the beam constants to a target rock (paper section 3): from E, nu, tensile and
compressive strength to k_n, k_s/k_n, eps_c and phi_c, by numerical tension and compression tests
of examples/uniaxial/in.uniaxial on several packings, and a potential file that loads like those
in potentials/.

    ./hfrac python -m hfrac.calibrate --E 1.6 --nu 0.25 --sigma-t 2.74e-3 --sigma-c 2.2e-2 \\
        --seeds 5 --out potentials/huang2013_calibrated.hfrac

What it uses (measured; doc in examples/uniaxial/README.md, Calibration):
- E and nu depend only on k_n and k_s/k_n, and E is proportional to k_n: nu is matched first on
  k_s/k_n by a secant iteration of elastic runs (no breaking), then k_n is scaled by E/E_measured.
- At fixed k_n and k_s/k_n the strengths scale with eps_c and phi_c together (eq. 3 is
  homogeneous of degree one in the strains when both are scaled; contacts and the geometric
  nonlinearity break this by 0.2 % at the paper's constants), so d ln sigma / d ln s = 1 for the
  scale s, and their ratio depends only on r = phi_c / eps_c. The strengths are matched by Newton
  steps in (ln s, ln r) whose two unknown slopes d ln sigma_t / d ln r and d ln sigma_c / d ln r
  are updated from the measured steps (a Broyden update of the one unknown column).
- Tension uses `rewind yes` (every load step cut back to the load of its first break): its peak
  is the load of the break that starts the failure, not a point of the load grid (fixed steps
  sample it up to a step low, 1.75 % at the paper's step). Compression, whose curve is flat at
  its peak, uses fixed load steps of eps_c/30 (the paper's 1e-4 at its eps_c; rewind took 1.4x
  as long at the paper's constants and about 5x at r = 12, measured), and stops 10 % past its
  peak. Both load steps are in
  proportion to eps_c, so the scale s moves the load grid with the break loads. Past the peak
  a compression step's avalanche is cut at a thirtieth of the discs' number of removals per
  load step (fix hfrac/relax maxbreak; 2.5x faster at r = 12 on packing 1, same peak): a
  removal at a fixed load only lowers the stress, so a stress already 10 % below the peak in a
  cut step is an upper bound of that step's, and the peak row itself must not be a cut one.
The runs of one iteration go side by side (--jobs processes).
"""
import argparse
import concurrent.futures
import datetime
import json
import math
import os
import shlex
import sys

import numpy as np

from . import run as hrun

TOP = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
INPUT = os.path.join(TOP, "examples", "uniaxial", "in.uniaxial")
# the paper's rock (section 3)
PAPER = {"E": 1.6, "nu": 0.25, "sigma_t": 2.74e-3, "sigma_c": 2.2e-2, "strain_t": 1.75e-3,
         "strain_c": 1.4e-2}
A_MIN, A_MAX = 1e-3, 1.0      # k_s/k_n searched in this range
PAST_DROP = 0.05   # a compression that ended unconverged is past its peak once this far below (Lab)
R_MIN, R_MAX = 0.1, 1e3       # phi_c/eps_c searched in this range
# d ln sigma / d ln r, the first Newton step's slopes (measured on the paper's sample: packing 1,
# 0.30 and 0.57 for r from 5/3 to 5, 0.14 and 0.47 from 5 to 12; packings 1-5, sigma_c 0.66 from
# 18.5 to 30); later steps use the measured ones. The mean strength ratio over packings 1-5
# against r, roughly: 3.0 (r / (5/3))^0.345 (r = 5/3: README's tables; r = 18.5: 6.86)
SLOPE_T, SLOPE_C = 0.1, 0.6


class CalibrationError(Exception):
    """A target the model cannot reach, or a run that failed."""


class Params:
    """A set of beam constants: means of k_n, eps_c, phi_c (standard deviations cv x mean),
    k_s/k_n and Phi."""

    def __init__(self, kn=1.0, ratio=0.2, epsc=0.003, phic=0.005, cv=(0.1, 0.1, 0.1), Phi=0.0):
        self.kn, self.ratio, self.epsc, self.phic, self.cv, self.Phi = kn, ratio, epsc, phic, cv, Phi

    def copy(self, **kw):
        p = Params(self.kn, self.ratio, self.epsc, self.phic, self.cv, self.Phi)
        for k, v in kw.items():
            setattr(p, k, v)
        return p

    def bond_coeff(self):
        c = self.cv
        return (f"bond_coeff * kn {self.kn:.6g} {c[0] * self.kn:.6g} ratio {self.ratio:.6g} "
                f"epsc {self.epsc:.6g} {c[1] * self.epsc:.6g} phic {self.phic:.6g} "
                f"{c[2] * self.phic:.6g} Phi {self.Phi:.6g} seed ${{seed}}")

    @staticmethod
    def read(path):
        """The constants of a potential file's bond_coeff line (kn, ratio, epsc, phic, Phi)."""
        with open(path) as f:
            line = next((l for l in f if l.startswith("bond_coeff")), None)
        if line is None:
            raise CalibrationError(f"{path}: no bond_coeff line")
        w = line.split()
        try:
            kn, knsd = float(w[w.index("kn") + 1]), float(w[w.index("kn") + 2])
            ec, ecsd = float(w[w.index("epsc") + 1]), float(w[w.index("epsc") + 2])
            pc, pcsd = float(w[w.index("phic") + 1]), float(w[w.index("phic") + 2])
            ratio = float(w[w.index("ratio") + 1])
            Phi = float(w[w.index("Phi") + 1]) if "Phi" in w else 0.0
        except (ValueError, IndexError):
            raise CalibrationError(f"{path}: expected kn, ratio, epsc and phic on its bond_coeff line")
        return Params(kn, ratio, ec, pc, (knsd / kn, ecsd / ec, pcsd / pc), Phi)

    def as_dict(self):
        return {"kn": self.kn, "ratio": self.ratio, "epsc": self.epsc, "phic": self.phic,
                "cv": list(self.cv), "Phi": self.Phi}


def properties(csv, sign, elastic=False, tol=None):
    """E, nu, peak stress (positive), strain at peak, beams broken before the peak's load step,
    and the post-peak drop at the end, from a stress_strain.csv of in.uniaxial (sign 1 tension,
    -1 compression). E and nu: least-squares slopes over the load steps up to half the peak
    (elastic: over all of them). With tol, load steps whose relaxation ended above it (not an
    equilibrium; at most the last one) are left out."""
    s = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    if tol is not None:
        s = s[s[:, 7] <= tol]
    step, eyy, exx, syy, broken = s[:, 0], s[:, 1], s[:, 2], s[:, 3], s[:, 4]
    ip = int(np.argmax(sign * syy))
    peak = sign * syy[ip]
    lin = step > 0
    if not elastic:
        lin &= (np.arange(len(syy)) <= ip) & (sign * syy <= 0.5 * peak)
    if lin.sum() < 2:
        raise CalibrationError(f"{csv}: fewer than two load steps below half the peak to fit E "
                               f"and nu (a smaller load step is needed)")
    E = np.polyfit(eyy[lin], syy[lin], 1)[0]
    nu = -np.polyfit(eyy[lin], exx[lin], 1)[0]
    return {"E": float(E), "nu": float(nu), "peak_stress": float(peak),
            "strain_at_peak": float(abs(eyy[ip])), "broken_at_peak": int(broken[max(ip - 1, 0)]),
            "drop_at_end": float((peak - sign * syy[-1]) / peak), "load_steps": int(step[-1]),
            "breaks_in_peak_step": int(s[ip, 5]), "peak_step": int(step[ip])}


class Lab:
    """The numerical tests of one calibration: packings of seeds 1..n in a work folder, and
    tension, compression and elastic runs of a parameter set on all of them, side by side."""

    def __init__(self, work, seeds, width, height, jobs, tol=1e-6, drop=0.1, steps=20000):
        work = os.path.abspath(work)
        self.work, self.seeds, self.jobs, self.tol = work, seeds, jobs, tol
        self.drop, self.steps, self.runs, self.evals, self.reused = drop, steps, 0, 0, 0
        self.wall = 0.0
        os.makedirs(work, exist_ok=True)
        from .network import write_data
        from .packing import pack
        self.data, self.maxbreak, self.discs = {}, {}, {}
        for s in seeds:
            path = os.path.join(work, f"packing{s}_{width:g}x{height:g}.data")
            if not os.path.exists(path):
                write_data(path, pack(width, height, seed=s))
            self.data[s] = path
            with open(path) as f:
                n = next(int(l.split()[0]) for l in f if l.strip().endswith(" atoms"))
            self.discs[s], self.maxbreak[s] = n, max(20, n // 30)

    def _one(self, out, kind, seed, de):
        os.makedirs(out, exist_ok=True)
        var = {"data": self.data[seed], "seed": seed, "sign": -1 if kind == "compression" else 1,
               "de": de, "tol": self.tol, "rewind": "yes" if kind == "tension" else "no",
               "break": "no" if kind == "elastic" else "yes",
               "steps": 3 if kind == "elastic" else self.steps,
               "unconverged": "continue" if kind == "compression" else "error",
               "drop": self.drop, "dump": 0, "out": out, "potdir": os.path.dirname(out),
               "pot": "params", "maxbreak": self.maxbreak[seed] if kind == "compression" else 10**9}
        wall = hrun.run_input(out, INPUT, var)
        csv = os.path.join(out, "stress_strain.csv")
        res = properties(csv, var["sign"], kind == "elastic", self.tol)
        res["ended"] = "elastic" if kind == "elastic" else "drop"
        if kind != "elastic" and res["drop_at_end"] <= self.drop:
            # past a compressive peak the crushing blocks need not have an equilibrium near the
            # last one (examples/uniaxial/README.md): a run that ended on a relaxation above tol
            # counts as past its peak once its last equilibrium fell PAST_DROP below the peak
            # (the largest dip before a peak measured: 3.0 %)
            rows = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
            last = int(rows[-1, 0])
            if kind == "compression" and last > res["load_steps"] and res["drop_at_end"] >= PAST_DROP:
                res["ended"] = "unconverged past the peak"
            else:
                raise CalibrationError(
                    f"{kind} on packing {seed} ended at load step {last} before it fell "
                    f"{100 * self.drop:g} % past its peak: {self.why(rows, var)} ({out})")
        if res["breaks_in_peak_step"] >= var["maxbreak"]:
            raise CalibrationError(f"{kind} on packing {seed}: its peak is in a load step cut at "
                                   f"{var['maxbreak']} removals ({out})")
        res["wall_time_s"] = wall
        return res

    def why(self, rows, var):
        """Why in.uniaxial ended a run (its fix halt conditions, or the step limit)."""
        if rows[-1, 7] > self.tol:
            return f"a relaxation stopped above tol (residual {rows[-1, 7]:.3g})"
        if rows[-1, 9] > 0.1 * self.discs[var["seed"]]:
            return f"more than a tenth of the discs in loose pieces ({int(rows[-1, 9])})"
        if int(rows[-1, 0]) >= var["steps"]:
            return f"the limit of {var['steps']} load steps"
        return "see its log.lammps"

    def key(self, params):
        """What an evaluation's results depend on besides the tests (as stored in JSON)."""
        return json.loads(json.dumps({"params": params.bond_coeff(), "seeds": self.seeds,
                                      "tol": self.tol, "drop": self.drop, "data": self.data}))

    def cached(self, params, kinds):
        """The results of an earlier evaluation in the work folder with the same constants,
        tests and settings (a rerun, or --sensitivity at a calibration's constants)."""
        import glob
        key = self.key(params)
        for path in sorted(glob.glob(os.path.join(self.work, "eval*", "result.json"))):
            with open(path) as f:
                d = json.load(f)
            if d.get("key") == key and all(k in d["results"] for k in kinds):
                say(f"reusing {os.path.dirname(path)}")
                self.evals += 1
                self.reused += 1
                return {k: d["results"][k] for k in kinds}
        return None

    def measure(self, params, kinds):
        """Each test in kinds ('elastic', 'tension', 'compression') on every packing with these
        constants: {kind: [properties of each seed]}."""
        cached = self.cached(params, kinds)
        if cached is not None:
            return cached
        self.evals += 1
        k = 1
        while os.path.exists(os.path.join(self.work, f"eval{k:02d}")):
            k += 1
        folder = os.path.join(self.work, f"eval{k:02d}")
        os.makedirs(folder)
        with open(os.path.join(folder, "params.hfrac"), "w") as f:
            f.write(params.bond_coeff() + "\n")
        # load steps in proportion to eps_c: tension about a tenth of its peak strain (about
        # 0.4 eps_c), compression the paper's 1e-4 at the paper's eps_c
        de = {"elastic": 1e-4, "tension": 0.04 * params.epsc, "compression": params.epsc / 30}
        # the long runs first, so that the short ones fill in beside them
        jobs = [(k, s) for k in sorted(kinds, key=("compression", "tension", "elastic").index)
                for s in self.seeds]
        t = datetime.datetime.now()
        with concurrent.futures.ThreadPoolExecutor(self.jobs) as ex:
            futs = [ex.submit(self._one, os.path.join(folder, f"{k}{s}"), k, s, de[k])
                    for k, s in jobs]
            res = [f.result() for f in futs]
        self.wall += (datetime.datetime.now() - t).total_seconds()
        self.runs += len(jobs)
        out = {k: [r for (kk, _), r in zip(jobs, res) if kk == k] for k in kinds}
        with open(os.path.join(folder, "result.json"), "w") as f:
            json.dump({"params": params.as_dict(), "results": out, "key": self.key(params)}, f,
                      indent=1)
        return out


def mean(rows, key):
    return float(np.mean([r[key] for r in rows]))


def sd(rows, key):
    return float(np.std([r[key] for r in rows], ddof=1)) if len(rows) > 1 else 0.0


def say(*a):
    print("[calibrate]", *a, flush=True)


def fit_elastic(lab, target, p, tol):
    """k_s/k_n for the target nu (secant on the measured nu), then k_n for the target E."""
    nu_t, E_t = target["nu"], target["E"]
    # first guess: the regular triangular lattice, nu = (1 - a)/(3 + a)
    a = min(max((1 - 3 * nu_t) / (1 + nu_t), A_MIN), A_MAX)
    hist = []
    for _ in range(10):
        rows = lab.measure(p.copy(ratio=a), ["elastic"])["elastic"]
        nu, E = mean(rows, "nu"), mean(rows, "E")
        say(f"k_s/k_n {a:.5g}: nu {nu:.5g}, E {E:.5g} (k_n {p.kn:.4g})")
        hist.append((a, nu, E))
        if abs(nu - nu_t) <= tol * nu_t:
            break
        if len(hist) > 1 and hist[-1][0] != hist[-2][0] and hist[-1][1] != hist[-2][1]:
            slope = (hist[-1][1] - hist[-2][1]) / (hist[-1][0] - hist[-2][0])
        else:   # the closed form's slope, scaled to the measured nu
            slope = -4 * nu / ((1 - a) * (3 + a)) if a < 1 else -0.5
        a_new = min(max(a - (nu - nu_t) / slope, A_MIN), A_MAX)
        if a_new == a:      # at a bound, and the target beyond it
            if a == A_MIN:
                raise CalibrationError(
                    f"nu {nu_t:g} is above the largest Poisson ratio of this lattice: "
                    f"{nu:.4g} at k_s/k_n = {A_MIN:g}")
            raise CalibrationError(f"nu {nu_t:g} is below the smallest Poisson ratio searched: "
                                   f"{nu:.4g} at k_s/k_n = {A_MAX:g}")
        a = a_new
    else:
        raise CalibrationError(f"nu did not converge in 10 elastic evaluations: {hist}")
    # E is proportional to k_n (with the standard deviation in proportion)
    return p.copy(ratio=a, kn=p.kn * E_t / E)


def fit_strength(lab, target, p, tol, maxit):
    """eps_c and phi_c for the target strengths: Newton steps in (ln s, ln r) with the measured
    slopes in r (see the module's doc). Returns the parameters and the last measurements."""
    st, sc = target["sigma_t"], target["sigma_c"]
    gt, gc = SLOPE_T, SLOPE_C
    prev = None
    for it in range(maxit):
        m = lab.measure(p, ["tension", "compression"])
        yt, yc = math.log(mean(m["tension"], "peak_stress")), math.log(mean(m["compression"], "peak_stress"))
        et, ec = math.log(st) - yt, math.log(sc) - yc
        r = p.phic / p.epsc
        say(f"eps_c {p.epsc:.5g}, phi_c {p.phic:.5g} (phi_c/eps_c {r:.4g}): sigma_t "
            f"{math.exp(yt):.5g}, sigma_c {math.exp(yc):.5g} (ratio {math.exp(yc - yt):.4g}, "
            f"target {sc / st:.4g})")
        if abs(et) <= math.log1p(tol) and abs(ec) <= math.log1p(tol):
            return p, m, it + 1
        if prev is not None:
            dls, dlr = math.log(p.epsc / prev[0].epsc), math.log(r / (prev[0].phic / prev[0].epsc))
            if abs(dlr) > 1e-3:     # the secant slopes of the unknown column
                gt = (yt - prev[1] - dls) / dlr
                gc = (yc - prev[2] - dls) / dlr
        if gc - gt < 0.02:
            gc = gt + 0.02      # the ratio grows with r (measured); keeps the step finite
        dlr = (ec - et) / (gc - gt)
        dlr = max(min(dlr, math.log(3.0)), -math.log(3.0))
        r_new = min(max(r * math.exp(dlr), R_MIN), R_MAX)
        if prev is not None and r_new == r and r in (R_MIN, R_MAX):
            ratio = math.exp(yc - yt)
            raise CalibrationError(
                f"the strength ratio {sc / st:.4g} is out of reach: phi_c/eps_c = {r:g} (the "
                f"{'largest' if r == R_MAX else 'smallest'} searched) gives {ratio:.4g}; nearest "
                f"set: {p.bond_coeff()}")
        dlr = math.log(r_new / r)
        dls = et - gt * dlr
        prev = (p, yt, yc)
        epsc = p.epsc * math.exp(dls)
        p = p.copy(epsc=epsc, phic=epsc * r_new)
    raise CalibrationError(f"the strengths did not reach {100 * tol:g} % in {maxit} evaluations; "
                           f"last set: {p.bond_coeff()}")


def summary(m):
    """Means and standard deviations of the measured properties over the seeds."""
    t, c = m["tension"], m["compression"]
    out = {}
    for name, rows, key in (("E", t, "E"), ("nu", t, "nu"), ("sigma_t", t, "peak_stress"),
                            ("sigma_c", c, "peak_stress"), ("strain_t", t, "strain_at_peak"),
                            ("strain_c", c, "strain_at_peak"), ("broken_t", t, "broken_at_peak"),
                            ("broken_c", c, "broken_at_peak")):
        out[name] = {"mean": mean(rows, key), "sd": sd(rows, key)}
    out["sigma_c/sigma_t"] = out["sigma_c"]["mean"] / out["sigma_t"]["mean"]
    out["compression_ended_unconverged"] = sum(r.get("ended") == "unconverged past the peak" for r in c)
    return out


SENS_PROPS = (("E", "E"), ("nu", "nu"), ("sigma_t", "sigma_t"), ("sigma_c", "sigma_c"),
              ("strain_t", "strain at peak, tension"), ("strain_c", "strain at peak, compression"))


def sensitivity(lab, p, h):
    """d ln property / d ln parameter by forward differences (each parameter times 1 + h)."""
    base = summary(lab.measure(p, ["tension", "compression"]))
    rows = {}
    for name in ("kn", "ratio", "epsc", "phic"):
        q = p.copy(**{name: getattr(p, name) * (1 + h)})
        m = summary(lab.measure(q, ["tension", "compression"]))
        rows[name] = {k: math.log(m[k]["mean"] / base[k]["mean"]) / math.log1p(h) for k, _ in SENS_PROPS}
        say(f"{name} x {1 + h:g}: " + ", ".join(f"{k} {v:+.3f}" for k, v in rows[name].items()))
    return base, rows


def sensitivity_table(rows):
    head = "| d ln (row) / d ln (column) | k_n | k_s/k_n | eps_c | phi_c |"
    lines = [head, "|---|---|---|---|---|"]
    for k, label in SENS_PROPS:
        lines.append(f"| {label} | " + " | ".join(f"{rows[n][k]:+.3f}" for n in ("kn", "ratio", "epsc", "phic"))
                     + " |")
    return "\n".join(lines)


def write_potential(path, p, target, meas, args, lab):
    today = datetime.date.today().isoformat()
    cmd = "./hfrac python -m hfrac.calibrate " + " ".join(shlex.quote(a) for a in args.argv)

    def f(k):
        return f"{meas[k]['mean']:.4g} +- {meas[k]['sd']:.2g}"
    lines = [
        f"# DATE: {today} UNITS: lj (dimensionless) SOURCE: hfrac.calibrate (paper section 3): "
        "beam constants fitted by tension and compression tests",
        f"# targets: E {target['E']:g} nu {target['nu']:g} sigma_t {target['sigma_t']:g} "
        f"sigma_c {target['sigma_c']:g}",
        f"# measured, mean +- sd over packing and beam seeds {lab.seeds[0]}-{lab.seeds[-1]} "
        f"({args.size}; tension with rewind yes, compression in load steps of eps_c/30): E {f('E')}, nu {f('nu')}, sigma_t {f('sigma_t')}, "
        f"sigma_c {f('sigma_c')} (ratio {meas['sigma_c/sigma_t']:.4g}), strain at peak tension "
        f"{f('strain_t')}, compression {f('strain_c')}; compression runs that ended on a "
        f"relaxation above tol past their peak: {meas['compression_ended_unconverged']}",
        f"# {lab.runs} test runs in {lab.evals} evaluations, {lab.wall:.0f} s wall with {lab.jobs} "
        f"jobs{f' ({lab.reused} evaluations reused from an earlier run)' if lab.reused else ''}; made by:",
        f"# {cmd}",
        "# include this file after read_data; ${seed} seeds the beam constants",
        p.bond_coeff(),
    ]
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def failure(e):
    """One line for a calibration that stopped: its message, or a failed run's folder and the
    ERROR line of its log."""
    text = str(e)
    if isinstance(e, RuntimeError) and "ERROR" in text:
        return f"{text.splitlines()[0].rstrip(':')}: {hrun.error_line(text).removeprefix('ERROR: ')}"
    return text.splitlines()[0] if text else type(e).__name__


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m hfrac.calibrate", description=__doc__.split("\n")[0])
    ap.add_argument("--E", type=float, default=PAPER["E"], help="Young's modulus (2D)")
    ap.add_argument("--nu", type=float, default=PAPER["nu"], help="Poisson ratio")
    ap.add_argument("--sigma-t", type=float, default=PAPER["sigma_t"], help="tensile strength")
    ap.add_argument("--sigma-c", type=float, default=PAPER["sigma_c"], help="compressive strength")
    ap.add_argument("--seeds", type=int, default=5, help="packings and beam seeds 1..N")
    ap.add_argument("--size", default="50x100", help="sample width x height (disc diameters)")
    ap.add_argument("--cv", type=float, nargs=3, default=(0.1, 0.1, 0.1), metavar=("KN", "EPSC", "PHIC"),
                    help="standard deviation / mean of k_n, eps_c, phi_c (default 0.1 each)")
    ap.add_argument("--Phi", type=float, default=0.0, help="the beams' shear parameter Phi")
    ap.add_argument("--tol", type=float, default=0.03, help="relative tolerance on each mean")
    ap.add_argument("--maxit", type=int, default=8, help="strength evaluations at most")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="runs side by side")
    ap.add_argument("--work", default=None, help="folder of the test runs (default: OUT.work)")
    ap.add_argument("--out", help="the potential file to write")
    ap.add_argument("--sensitivity", metavar="FILE",
                    help="instead of calibrating: d ln property / d ln parameter at this potential "
                         "file's constants (forward differences of --step), a markdown table")
    ap.add_argument("--step", type=float, default=0.1, help="relative step of --sensitivity")
    args = ap.parse_args(argv)
    if not args.out and not args.sensitivity:
        ap.error("--out FILE (the potential file to write) or --sensitivity FILE is needed")
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        w, h = (float(x) for x in args.size.lower().split("x"))
    except ValueError:
        ap.error(f"--size {args.size}: expected WIDTHxHEIGHT, for example 50x100")
    for k in ("E", "sigma_t", "sigma_c"):
        v = getattr(args, k)
        if not (math.isfinite(v) and v > 0):
            ap.error(f"--{k.replace('_', '-')} {v:g}: must be a positive number")
    if not (math.isfinite(args.nu) and 0 < args.nu < 0.5):
        ap.error(f"--nu {args.nu:g}: must be in (0, 0.5)")
    if not (w >= 5 and h >= 5 and args.seeds >= 1 and 0 < args.tol < 1 and args.jobs >= 1):
        ap.error("--size at least 5x5, --seeds and --jobs at least 1, --tol in (0, 1)")
    if any(not 0 <= c < 1 for c in args.cv) or args.Phi < 0:
        ap.error("--cv in [0, 1), --Phi >= 0")
    target = {"E": args.E, "nu": args.nu, "sigma_t": args.sigma_t, "sigma_c": args.sigma_c}
    lab = Lab(args.work or os.path.abspath(args.out or args.sensitivity + ".sens") + ".work",
              list(range(1, args.seeds + 1)), w, h, args.jobs)
    t0 = datetime.datetime.now()
    if args.sensitivity:
        try:
            base, rows = sensitivity(lab, Params.read(args.sensitivity), args.step)
        except (CalibrationError, RuntimeError, OSError) as e:
            print(f"ERROR: {failure(e)}", file=sys.stderr)
            return 2
        table = sensitivity_table(rows)
        with open(os.path.join(lab.work, "sensitivity.json"), "w") as fh:
            json.dump({"potential": args.sensitivity, "step": args.step, "base": base,
                       "d_ln_property_d_ln_parameter": rows, "seeds": lab.seeds,
                       "size": args.size, "runs": lab.runs,
                       "wall_s": (datetime.datetime.now() - t0).total_seconds()}, fh, indent=1)
        print(table)
        return 0
    try:
        p = fit_elastic(lab, target, Params(cv=tuple(args.cv), Phi=args.Phi), args.tol / 10)
        # start: r from the rough power law above, eps_c from sigma_t = 0.55 E eps_c (measured
        # at r = 18.5)
        r = min(max(5.0 / 3.0 * (args.sigma_c / args.sigma_t / 3.0) ** (1 / 0.345), R_MIN), R_MAX)
        epsc = args.sigma_t / (0.55 * args.E)
        p = p.copy(epsc=epsc, phic=epsc * r)
        p, m, n = fit_strength(lab, target, p, args.tol, args.maxit)
    except (CalibrationError, RuntimeError) as e:
        print(f"ERROR: {failure(e)}", file=sys.stderr)
        return 2
    meas = summary(m)
    for k in ("E", "nu"):
        if abs(meas[k]["mean"] / target[k] - 1) > args.tol:
            print(f"ERROR: {k} of the tension tests {meas[k]['mean']:.4g} is more than "
                  f"{100 * args.tol:g} % off the target {target[k]:g}", file=sys.stderr)
            return 2
    write_potential(args.out, p, target, meas, args, lab)
    total = (datetime.datetime.now() - t0).total_seconds()
    with open(os.path.join(lab.work, "calibration.json"), "w") as fh:
        json.dump({"target": target, "params": p.as_dict(), "measured": meas, "runs": lab.runs,
                   "evaluations": lab.evals, "strength_evaluations": n, "wall_s": total,
                   "seeds": lab.seeds, "size": args.size, "jobs": lab.jobs}, fh, indent=1)
    say(f"{p.bond_coeff()}")
    say(f"E {meas['E']['mean']:.4g}, nu {meas['nu']['mean']:.4g}, sigma_t {meas['sigma_t']['mean']:.4g}, "
        f"sigma_c {meas['sigma_c']['mean']:.4g}; strain at peak {100 * meas['strain_t']['mean']:.3g} % "
        f"(paper {100 * PAPER['strain_t']:.3g} %) and {100 * meas['strain_c']['mean']:.3g} % "
        f"(paper {100 * PAPER['strain_c']:.3g} %)")
    say(f"{lab.runs} runs, {total:.0f} s; wrote {args.out} (runs in {lab.work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
