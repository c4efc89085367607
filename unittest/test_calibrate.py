"""hfrac.calibrate: the beam constants fitted to a target rock by tension and compression tests
(issue: calibration). Small samples (20 x 40, 2 seeds) and a loose tolerance for the default
suite; the paper's rock at its size is examples/uniaxial/README.md's command."""
import json
import math
import os
import subprocess
import sys

import pytest

from conftest import TOP, refused
from hfrac.calibrate import Params, properties
from hfrac.run import clean_env

SMALL = ["--size", "20x40", "--seeds", "2", "--jobs", "2"]


def calibrate(args, timeout=900):
    return subprocess.run([sys.executable, "-m", "hfrac.calibrate"] + args, capture_output=True,
                          text=True, timeout=timeout, env=dict(clean_env(), PYTHONPATH=os.path.join(TOP, "python")))


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """The paper's rock (the module's defaults) on 2 small packings to 5 %."""
    d = tmp_path_factory.mktemp("calibrate")
    out = d / "rock.hfrac"
    p = calibrate(SMALL + ["--tol", "0.05", "--out", str(out)])
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return out, json.load(open(str(out) + ".work/calibration.json"))


def test_calibration_reaches_the_targets(calibrated):
    """The four means within the tolerance, read again from the runs' own stress_strain.csv of
    the evaluation with the written constants (not from the module's summary), and the record
    in the potential file."""
    import glob
    import numpy as np
    out, res = calibrated
    text = out.read_text()
    line = [l for l in text.splitlines() if l.startswith("bond_coeff")][0]
    folder = [os.path.dirname(f) for f in glob.glob(str(out) + ".work/eval*/params.hfrac")
              if open(f).read().strip() == line][0]
    peaks, E, nu = {}, [], []
    for kind, sign in (("tension", 1), ("compression", -1)):
        for s in (1, 2):
            a = np.loadtxt(os.path.join(folder, f"{kind}{s}", "stress_strain.csv"), delimiter=",",
                           skiprows=1, ndmin=2)
            peaks.setdefault(kind, []).append((sign * a[:, 3]).max())
            if kind == "tension":   # the first two load steps are elastic (no beam broken yet)
                assert a[2, 4] == 0
                E.append(a[2, 3] / a[2, 1])
                nu.append(-a[2, 2] / a[2, 1])
    t = res["target"]
    assert np.mean(E) == pytest.approx(t["E"], rel=0.05)
    assert np.mean(nu) == pytest.approx(t["nu"], rel=0.05)
    assert np.mean(peaks["tension"]) == pytest.approx(t["sigma_t"], rel=0.05)
    assert np.mean(peaks["compression"]) == pytest.approx(t["sigma_c"], rel=0.05)
    assert "targets: E 1.6 nu 0.25 sigma_t 0.00274 sigma_c 0.022" in text
    assert "hfrac.calibrate" in text and "--size 20x40" in text
    # the paper's strength ratio needs phi_c well above eps_c (with r = 5/3 it is about 3-4)
    assert res["params"]["phic"] / res["params"]["epsc"] > 5


def test_calibrated_set_holds_on_a_packing_it_was_not_fitted_on(calibrated, tmp_path):
    """The written file loads like potentials/*.hfrac; on packing and beam seed 3 (not among
    the fitted 1-2) E and nu are within 3 standard deviations of their spread over packings of
    this size (measured: about 2.5 % for E and nu at 20 x 40, against 1 % at 50 x 100), and the
    tensile strength within 35 % (its spread here is about 10 %)."""
    out, _ = calibrated
    sys.path.insert(0, os.path.join(TOP, "examples", "uniaxial"))
    import run as uniaxial
    os.makedirs(tmp_path / "pot", exist_ok=True)
    (tmp_path / "pot" / "rock.hfrac").write_text(out.read_text())
    res = uniaxial.main(["--mode", "tension", "--seed", "3", "--packing-seed", "3", "--width", "20",
                         "--height", "40", "--rewind", "yes", "--de", "1e-4", "--no-plots",
                         "--pot", "rock", "--potdir", str(tmp_path / "pot"),
                         "--out", str(tmp_path / "t")])
    assert res["E"] == pytest.approx(1.6, rel=0.08)
    assert res["nu"] == pytest.approx(0.25, rel=0.08)
    assert res["peak_stress"] == pytest.approx(2.74e-3, rel=0.35)


def test_calibration_to_another_rock(tmp_path):
    """A rock the start values were not measured on: E ten times the paper's, nu 0.2, a tensile
    strain at peak five times smaller and a strength ratio of 6."""
    out = tmp_path / "other.hfrac"
    p = calibrate(SMALL + ["--E", "16", "--nu", "0.2", "--sigma-t", "5e-3", "--sigma-c", "3e-2",
                           "--tol", "0.05", "--out", str(out)])
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    res = json.load(open(str(out) + ".work/calibration.json"))
    for k, v in (("E", 16), ("nu", 0.2), ("sigma_t", 5e-3), ("sigma_c", 3e-2)):
        assert res["measured"][k]["mean"] == pytest.approx(v, rel=0.05), k
    # E is proportional to k_n: ten times the paper's E needs about ten times its k_n
    assert 8 < res["params"]["kn"] < 16


def test_a_poisson_ratio_the_lattice_cannot_give_stops_with_a_message(tmp_path):
    p = calibrate(SMALL + ["--nu", "0.4", "--out", str(tmp_path / "x.hfrac")])
    assert p.returncode == 2
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("ERROR: nu 0.4 is above the largest Poisson ratio of this lattice")
    assert not (tmp_path / "x.hfrac").exists()


def test_a_compression_that_ends_before_its_peak_stops_with_its_cause(tmp_path):
    """Equal tensile and compressive strength: the start puts phi_c/eps_c at the smallest
    searched (0.1), where the rotation term of eq. 3 breaks beams everywhere and more than a
    tenth of the discs come loose before the compressive peak: a one-line error with the cause."""
    p = calibrate(SMALL + ["--sigma-c", "2.74e-3", "--out", str(tmp_path / "x.hfrac")])
    assert p.returncode == 2
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("ERROR: compression on packing ")
    assert "before it fell 10 % past its peak: more than a tenth of the discs in loose pieces" in last
    assert not (tmp_path / "x.hfrac").exists()


@pytest.mark.parametrize("args, message", [
    (["--nu", "0.6"], "--nu 0.6: must be in (0, 0.5)"),
    (["--sigma-t", "-1"], "--sigma-t -1: must be a positive number"),
    (["--E", "nan"], "--E nan: must be a positive number"),
    (["--size", "20by40"], "--size 20by40: expected WIDTHxHEIGHT"),
    ([], "--out FILE (the potential file to write) or --sensitivity FILE is needed"),
])
def test_bad_arguments(args, message, tmp_path):
    p = calibrate(args + (["--out", str(tmp_path / "x.hfrac")] if args else []), timeout=60)
    assert p.returncode == 2 and message in p.stderr


def test_params_round_trip(tmp_path):
    """A potential file's constants read back as written (the sensitivity mode reads them)."""
    p = Params(kn=1.3, ratio=0.17, epsc=0.0031, phic=0.064, cv=(0.1, 0.05, 0.2), Phi=0.5)
    f = tmp_path / "p.hfrac"
    f.write_text("# x\n" + p.bond_coeff() + "\n")
    q = Params.read(f)
    for k in ("kn", "ratio", "epsc", "phic", "Phi"):
        assert getattr(q, k) == pytest.approx(getattr(p, k), rel=1e-6)
    assert q.cv == pytest.approx(p.cv, rel=1e-6)


def test_properties_fit(tmp_path):
    """E and nu are the slopes up to half the peak, the peak and its strain those of the largest
    stress, from a stress_strain.csv with a known linear part."""
    rows = ["step,eyy,exx,syy,broken,breaks_in_step,iterations,residual,load_fraction,loose"]
    for k in range(8):
        e = 1e-4 * k
        s = 1.5 * e if k <= 6 else 0.2 * 1.5 * 6e-4
        rows.append(f"{k},{e},{-0.2 * e},{s},{0 if k < 7 else 50},0,1,0,1,0")
    f = tmp_path / "s.csv"
    f.write_text("\n".join(rows) + "\n")
    r = properties(f, 1)
    assert r["E"] == pytest.approx(1.5) and r["nu"] == pytest.approx(0.2)
    assert r["peak_stress"] == pytest.approx(9e-4) and r["strain_at_peak"] == pytest.approx(6e-4)
    assert r["drop_at_end"] == pytest.approx(0.8) and math.isfinite(r["E"])


def test_a_failed_run_is_one_line_with_its_error():
    from hfrac.calibrate import failure
    e = RuntimeError("lmp failed in /x/eval03/tension1:\nLAMMPS (4 Feb 2025)\nERROR: Fix hfrac/relax "
                     "stopped at residual 2 > tol 1e-06 (src/HFRAC/fix_hfrac_relax.cpp:553)\nLast command: run\n")
    assert failure(e) == ("lmp failed in /x/eval03/tension1: Fix hfrac/relax stopped at residual 2 > "
                          "tol 1e-06 (src/HFRAC/fix_hfrac_relax.cpp:553)")


@pytest.mark.parametrize("argv, says", [
    (["--de", "0"], "--de must be a positive number"),
    (["--width", "-20"], "--width must be a positive number"),
    (["--steps", "0"], "--steps, --maxiter and --np must be at least 1"),
])
def test_the_uniaxial_driver_refuses_bad_options(argv, says, tmp_path, capsys):
    sys.path.insert(0, os.path.join(TOP, "examples", "uniaxial"))
    import run as uniaxial
    refused(uniaxial.main, argv + ["--out", str(tmp_path / "out")], says, capsys,
            str(tmp_path / "out"))


def test_a_load_step_too_large_to_fit_e_and_nu_ends_with_one_line(tmp_path):
    # de 1e-2 is 3 times eps_c: the sample breaks in its first step, and no two steps below
    # half the peak are left to fit E and nu. The run ends with the calibration's message
    sys.path.insert(0, os.path.join(TOP, "examples", "uniaxial"))
    import run as uniaxial
    with pytest.raises(SystemExit) as e:
        uniaxial.main(["--width", "20", "--height", "40", "--de", "1e-2", "--no-plots",
                       "--out", str(tmp_path / "out")])
    assert "fewer than two load steps below half the peak" in str(e.value.code)
