"""The units helper (python/hfrac/units.py) against the paper's statements (section 4)."""
import math
import subprocess
import sys

import pytest

from conftest import TOP, clean_env
from hfrac.units import Scales

# a grain-sized length unit, a water-like compressibility, a granite-like modulus
L, CT, E0 = 1e-3, 1e-9, 30e9


def test_paper_lambda_vertical_and_horizontal_well():
    # section 4.1: lambda ~ 1e-8 for k0 ~ 1e-19 m^2 and mu ~ 1e-2 Pa s; section 4.2: the same
    # rock with mu = 0.8 Pa s gives lambda ~ 1e-10 (80 x the viscosity: 80 x smaller)
    s = Scales(E0=E0, L=L, t=1e-6, ct=CT)
    lam1 = s.lam(1e-19, 1e-2)
    assert lam1 == pytest.approx(1e-8, rel=1e-12)
    assert s.lam(1e-19, 0.8) == pytest.approx(lam1 / 80, rel=1e-12)
    # water (1e-3 Pa s) is 10 x the paper's high-viscosity lambda
    assert s.lam(1e-19, 1e-3) == pytest.approx(10 * lam1, rel=1e-12)


def test_round_trips_and_cubic_law_consistency():
    s = Scales.for_lambda(1e-8, 1e-19, 1e-2, E0, L, CT, E_lat=1.6)
    assert s.lam(1e-19, 1e-2) == pytest.approx(1e-8, rel=1e-12)
    assert s.stress == pytest.approx(E0 / 1.6)
    # 80 MPa (section 4.2) in the units of a lattice of modulus 1.6
    assert s.pressure(80e6) == pytest.approx(80e6 * 1.6 / E0)
    assert s.pressure_si(s.pressure(80e6)) == pytest.approx(80e6)
    assert s.rate_si(s.rate(1e-5)) == pytest.approx(1e-5)
    assert s.permeability_si(s.lam(1e-19, 1e-2), 1e-2) == pytest.approx(1e-19)
    assert s.viscosity_si(s.lam(1e-19, 1e-2), 1e-19) == pytest.approx(1e-2)
    assert s.time_si(s.time(7.0)) == pytest.approx(7.0)
    # fix hfrac/flow's fracture conductance is lambda / kmatrix * b^3 / 12 per node distance;
    # in SI a crack of aperture b (m) carries b^3 / (12 mu) dP/dx per unit thickness: the
    # dimensionless flux must be that, over the flux unit c_T S L^2 / t
    b, dPdx = 1e-5, 1e9    # m, Pa/m
    q_si = b ** 3 / (12 * 1e-2) * dPdx
    d = s.inputs(1e-19, 1e-2)
    q_dimless = d["lambda"] / d["kmatrix"] * s.length(b) ** 3 / 12 * s.pressure(dPdx * L)
    assert q_dimless == pytest.approx(s.rate(q_si), rel=1e-12)
    # fracture storage is 1 / (c_T S)
    assert d["fstore"] == pytest.approx(1.0 / (CT * E0 / 1.6))


@pytest.mark.parametrize("bad", [dict(E0=0.0), dict(L=-1.0), dict(t=math.nan), dict(ct=math.inf)])
def test_bad_scales(bad):
    kw = dict(E0=E0, L=L, t=1e-6, ct=CT)
    kw.update(bad)
    with pytest.raises(ValueError, match="must be finite and > 0"):
        Scales(**kw)


def test_command_line():
    cmd = [sys.executable, "-m", "hfrac.units", "--E0", "30e9", "--L", "1e-3", "--ct", "1e-9",
           "--k0", "1e-19", "--mu", "1e-2", "--lam", "1e-8", "--P", "80e6"]
    env = dict(clean_env(), PYTHONPATH=f"{TOP}/python")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    assert "lambda 1e-08" in p.stdout
    assert "time unit 1e-06 s" in p.stdout
    p = subprocess.run(cmd[:-2] + ["--mu", "-1"], capture_output=True, text=True, env=env)
    assert p.returncode == 2 and "k0 and mu must be > 0" in p.stderr
