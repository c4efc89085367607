"""The perforated horizontal wellbore (examples/horizontal_well) up to its breakdown: the cased
slot holds the confinement, the wellbore starts at its start pressure and fills at the rate over
its storage, and the first beams break at the perforations."""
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


def test_the_cased_slot_holds_and_breakdown_is_at_the_perforations(breakdown):
    out, par = breakdown
    br = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    assert len(br) > 0
    # nothing breaks in the setup under the confinement (without the casing and the start
    # pressure the slot's ends crushed there)
    assert br[:, 0].min() > 0
    # the first beams break next to a perforation (within its width and one bond of its
    # walls), at or above the casing
    first = br[br[:, 0] == br[:, 0].min()]
    dx = np.abs(first[:, 4][:, None] - np.array(horizontal.PERFS)[None, :]).min(axis=1)
    assert np.all(dx < 2.0)
    assert np.all(first[:, 5] > horizontal.RW)
    # and only once the wellbore's pressure exceeds the horizontal stress it started at
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    step = int(br[:, 0].min())
    assert st[st[:, 0] > 0][step - 1, 1] > par["sxx"]
