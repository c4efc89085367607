"""The perforated horizontal wellbore (examples/horizontal_well) up to its breakdown: the
perforations hold the confinement, the wellbore starts at its start pressure and fills at the
rate over its storage, and the first beams break at the perforations at a pressure set by the
stresses and the rock's strength."""
import os
import sys

import numpy as np
import pytest

from conftest import TOP

sys.path.insert(0, os.path.join(TOP, "examples", "horizontal_well"))
import horizontal  # noqa: E402

from hfrac import fracture  # noqa: E402


@pytest.fixture(scope="module")
def breakdown(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("hw"))
    wall, par = horizontal.run(out, 1, steps=22)
    return out, par


def test_wellbore_starts_at_its_pressure_and_fills_at_the_rate(breakdown):
    out, par = breakdown
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    st = st[st[:, 0] > 0]
    quiet = st[st[:, 5] == 0]
    assert len(quiet) > 5
    # no fracture yet (matrix no): p = start + injected / storage, exactly
    expected = par["sxx"] + quiet[:, 2] / horizontal.wellbore_area()
    assert np.allclose(quiet[:, 1], expected, rtol=1e-9)


def test_the_perforations_hold_and_breakdown_is_at_them(breakdown):
    out, par = breakdown
    br = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    assert len(br) > 0
    # nothing breaks in the setup under the confinement
    assert br[:, 0].min() > 0
    # the first beams break next to a perforation (within its width and one bond of its
    # walls)
    first = br[br[:, 0] == br[:, 0].min()]
    dx = np.abs(first[:, 4][:, None] - np.array(horizontal.PERFS)[None, :]).min(axis=1)
    assert np.all(dx < 2.0)
    # breakdown takes the rock's strength (the lattice's tensile strength T is 1.5e-3 to
    # 2.2e-3, examples/uniaxial) on top of the horizontal stress the perforations open against:
    # above sxx + 1e-3 (less than T for the concentration at a perforation's end), and below the
    # wall of a round hole in its worst orientation, 3 syy - sxx + T (Hubbert and Willis;
    # measured on packing seed 1: 2.38e-3 against 0.85e-3 + 1e-3 and 6.4e-3)
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    pb = fracture.pressures(st[st[:, 0] > 0])["breakdown"]
    assert par["sxx"] + 1e-3 < pb < 3 * par["syy"] - par["sxx"] + 2.2e-3
