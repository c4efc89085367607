"""A pressurised straight crack against Sneddon, and the lattice's toughness from pre-cut cracks
(examples/crack/crack.py, issue 11)."""
import os
import sys

import pytest

from conftest import TOP

sys.path.insert(0, os.path.join(TOP, "examples", "crack"))
import crack  # noqa: E402


def test_sneddon_opening_volume_and_face_force(tmp):
    # a = 6 (6 bond lengths) in a 120 x 120 sample held on its rim (20 a: the rim's stiffening
    # is 1-2 % of the opening), force cell. Sneddon at the measured pressure with the lattice's
    # uniaxial E (1.279 +- 1 % over seeds): the centre opening within 5 %, the volume within
    # 6 %; the force on each face is p times the length of the crack's dual edges, which end
    # in the tip pores beyond the cut: p 2a times 1.064 here (1.017 at a = 12), and the pressure
    # forces balance exactly (every dual edge pushes two discs apart equally)
    r = crack.sneddon(6.0, 120.0, 1, str(tmp))
    assert r["bonds_per_half_length"] > 5.5
    assert r["centre_opening_ratio"] == pytest.approx(1.0, abs=0.05)
    assert r["volume_ratio"] == pytest.approx(1.0, abs=0.06)
    assert 1.0 < r["face_force_ratio"] < 1.1
    assert r["force_sum"] < 1e-10
    assert r["profile_rms_error"] < 0.08
