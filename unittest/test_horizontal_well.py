"""The perforated horizontal wellbore (examples/horizontal_well) up to its breakdown: the
perforations hold the confinement, the wellbore starts at its start pressure and fills at the
rate over its storage, and the first beams break at the perforations at a pressure set by the
stresses and the rock's strength."""
import os
import sys

import numpy as np
import pytest

from conftest import TOP, refused

sys.path.insert(0, os.path.join(TOP, "examples", "horizontal_well"))
import horizontal  # noqa: E402

from hfrac import fracture  # noqa: E402


@pytest.fixture(scope="module")
def breakdown(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("hw"))
    # the first beams break at step 28 (t = 14), the first crack stands 2 above its perforation
    # at step 35 and the second at step 39 (examples/horizontal_well, seed 1)
    wall, par = horizontal.run(out, 1, steps=44)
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
    # measured on packing seed 1: 2.64e-3 against 0.85e-3 + 1e-3 and 6.4e-3)
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    pb = fracture.pressures(st[st[:, 0] > 0])["breakdown"]
    assert par["sxx"] + 1e-3 < pb < 3 * par["syy"] - par["sxx"] + 2.2e-3


def test_one_crack_first_and_a_second_once_the_pressure_has_built_up(breakdown):
    # Fig. 9a-b: one crack grows alone from a perforation while the wellbore pressure rises;
    # a second starts later, at a higher pressure, the first having grown on meanwhile
    out, par = breakdown
    res = horizontal.analyse(out, 1, 0.0, par)
    grown = sorted((c for c in res["cracks"] if c["grew"]), key=lambda c: c["grew"][0])
    assert len(grown) >= 2
    first, second = grown[0], grown[1]
    assert second["grew"][0] > first["grew"][0]
    assert second["grew"][1] > first["grew"][1]
    h = dict((t, h) for t, h in first["history"])
    assert h[second["grew"][0]] > h[first["grew"][0]]
    # the pressure builds up: the wellbore's storage takes most of the rate (the viscous fluid
    # fills the cracks slowly), so the pressure at the second crack's start exceeds the
    # breakdown pressure by more than the rounding of the coupling
    assert second["grew"][1] > res["pressures"]["breakdown"] * (1.0 + 1e-3)


def test_the_stop_rules_measure_the_fed_cracks(breakdown):
    # steps.txt's last two columns (fix hfrac/flow's f_flow[20] and f_flow[26]) against the
    # same measure done here on the last dump: the broken throats joined to the wellbore's node
    # (the one past the last pore) through broken throats, and the others, by the largest y of
    # their bonds' midpoints (the data file's positions: the beams' reference geometry)
    out, par = breakdown
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    prefix = os.path.join(out, "frames", "pores")
    last = fracture.Frame(prefix, fracture.frames(prefix)[-1])
    assert last.step == len(st[st[:, 0] > 0])    # the dump of the last step
    xy, _, _ = fracture.read_data(os.path.join(out, "hwell.data"))
    th = last.broken()
    well = len(last.pores)
    fed, reached, grew = set(), {well}, True
    while grew:
        grew = False
        for k, (a, b) in enumerate(th[:, 2:4].astype(int)):
            if k not in fed and (a in reached or b in reached):
                fed.add(k)
                grew = True
                reached.update(n for n in (a, b) if n >= 0)
    y = 0.5 * (xy[th[:, 0].astype(int), 1] + xy[th[:, 1].astype(int), 1])
    off = [k for k in range(len(th)) if k not in fed]
    assert len(fed) >= 10    # two cracks have grown by the last step
    assert st[-1, 7] == pytest.approx(y[list(fed)].max(), abs=1e-9)
    assert st[-1, 8] == pytest.approx(y[off].max() if off else 0.0, abs=1e-9)
    assert st[-1, 7] < horizontal.YSTOP and horizontal.ended(st) == "steps"


class _Frame:
    """A dump with the given pores (x, y) and broken throats (tag1, tag2, pore1, pore2)."""

    def __init__(self, pores, throats):
        self.pores = np.array([[x, y, 0.0, 1.0] for x, y in pores])
        self.t = np.array([[a, b, n1, n2, 1, 0.1, 1.0] for a, b, n1, n2 in throats], dtype=float)

    def broken(self):
        return self.t


def test_a_crack_that_drifts_past_the_midline_stays_its_perforations():
    # The crack of the perforation at x = 35 opens onto the wellbore (node 99, past the pores)
    # and climbs through pores 0-5 while it drifts to x = 28, past the midline (x = 30) between
    # it and the perforation at x = 25;
    # a short crack at x = 25 climbs through pores 10-11, then meets it at pore 5 (step 4); a
    # microcrack at pore 20, met by nothing, stays off the cracks. By x alone, the upper part
    # of the 35 crack was the 25 crack's.
    P = horizontal.PERFS
    hp = horizontal.HP
    pores = [(35.0, hp + 1), (34.0, hp + 4), (32.0, hp + 8), (30.0, hp + 12), (29.0, hp + 16),
             (28.0, hp + 20)] + [(0.0, 0.0)] * 4 + [(25.0, hp + 1), (26.0, hp + 5)] + \
        [(0.0, 0.0)] * 8 + [(60.0, 40.0)]
    # beams: (step, tag1, tag2, x, y) and their throat's pores
    beams = [(1, 1, 2, 35.0, hp + 0.5, 99, 0), (2, 2, 3, 34.5, hp + 2, 0, 1),
             (2, 3, 4, 33.0, hp + 6, 1, 2), (3, 4, 5, 31.0, hp + 10, 2, 3),
             (3, 5, 6, 29.5, hp + 14, 3, 4), (3, 6, 7, 28.5, hp + 18, 4, 5),
             (2, 10, 11, 25.0, hp + 0.5, 99, 10), (3, 11, 12, 25.5, hp + 3, 10, 11),
             (4, 12, 13, 27.0, hp + 12, 11, 5), (2, 20, 21, 60.0, 40.0, 20, -1)]
    br = np.array([[s, a, b, 1.0, x, y, 0.0, 0.0, k + 1] for k, (s, a, b, x, y, _, _)
                   in enumerate(beams)])
    frame = _Frame(pores, [(a, b, n1, n2) for _, a, b, _, _, n1, n2 in beams])
    st = np.array([[0.5 * k, 1e-3 * k, 0, 0, 0, 0, 0, 0] for k in range(1, 6)])
    out, off = horizontal.cracks(br, st, frame)
    c = {d["x"]: d for d in out}
    assert off == 1
    assert c[35.0]["height"] == pytest.approx(18.0)
    assert c[35.0]["drift"] == pytest.approx(28.5 - 35.0)
    assert c[35.0]["started"] == 0.5
    assert c[25.0]["height"] == pytest.approx(12.0)
    assert c[25.0]["started"] == 1.0
    # 2 above the tip: the 35 crack at step 2 (hp + 6), the 25 crack at step 3 (hp + 3)
    assert c[35.0]["grew"] == [1.0, pytest.approx(2e-3)]
    assert c[25.0]["grew"] == [1.5, pytest.approx(3e-3)]
    # they meet at pore 5, at step 4 (t = 2)
    assert c[25.0]["meets"] == [[35.0, 2.0, pytest.approx(hp + 20)]]
    assert c[35.0]["meets"] == [[25.0, 2.0, pytest.approx(hp + 20)]]
    assert all(c[x]["started"] is None for x in P if x not in (25.0, 35.0))


@pytest.mark.parametrize("argv, says", [
    (["--steps", "0"], "--steps and --np must be at least 1"),
    (["--Km", "0"], "--Km must be a positive number"),
    (["--E0", "-30"], "--E0 must be a positive number"),
    (["--E0", "nan"], "--E0 must be a positive number"),
    (["--surround", "stiff"], "--surround must be a stiffness or auto"),
    (["--surround", "-0.01"], "--surround must be a stiffness >= 0 or auto"),
    (["--pot", "granite"], "--pot: invalid choice: 'granite'"),
])
def test_bad_scene_options_stop_with_one_line(argv, says, tmp_path, capsys):
    refused(horizontal.main, argv + ["--out", str(tmp_path)], says, capsys, str(tmp_path))


def test_the_inputs_defaults_are_the_drivers():
    # in.horizontal run by hand (lmp -in) is horizontal.py's default scene: its index defaults
    # are the values horizontal.run passes, to the 6 digits they are written with
    text = open(os.path.join(TOP, "examples", "horizontal_well", "in.horizontal")).read()
    given = dict(line.split()[1:4:2] for line in text.splitlines()
                 if line.startswith("variable ") and line.split()[2] == "index")
    par = horizontal.inputs()
    want = {"q": par["q"], "km": par["km"], "fstore": par["fstore"], "sxx": par["sxx"],
            "syy": par["syy"], "pw0": par["sxx"], "lam": par["lam"],
            "surround": horizontal.surround_stiffness(), "wstore": horizontal.wellbore_area(),
            "ystop": horizontal.YSTOP}
    for name, value in want.items():
        assert float(given[name]) == pytest.approx(value, rel=1e-5), name
    assert given["pot"] == horizontal.POT and given["hold"] == "free" and given["loose"] == "open"


def test_which_rule_ended_the_run():
    # the last row of steps.txt: ..., the fed cracks' top (column 8), the other beams' (9)
    def row(top, off):
        return np.array([[30.0, 4e-3, 0.4, 0.3, 0.1, 200, 10, top, off]])

    Y = horizontal.YSTOP
    assert horizontal.ended(row(Y + 0.1, 0.0)) == "stop height"
    assert horizontal.ended(row(Y + 0.1, Y + 2.0)) == "stop height"    # both: the cracks'
    assert horizontal.ended(row(Y - 5.0, Y + 0.1)) == "off the cracks"
    assert horizontal.ended(row(Y - 5.0, Y - 1.0)) == "steps"
    assert horizontal.ended(row(Y + 0.1, 0.0), stopped="ERROR: ...") == "error"
    assert set(horizontal.ENDS) == {"error", "stop height", "off the cracks", "steps"}


def test_the_calibrated_beams_at_a_rocks_strength_leave_the_axis_whole(tmp_path):
    # --pot huang2013_calibrated --E0 10 (README, The calibrated beams at a rock's strength):
    # the vertical stress 1.28e-2 is 0.58 of that set's compressive strength, so the pillars
    # between the perforations are not crushed (no beam breaks at a negative strain), and a
    # crack grows from a perforation before the wellbore pressure lifts the rock off the axis:
    # few breaks below the perforations' tips (measured 0-4 % on seeds 1-7, against 15-64 %
    # with the paper's constants at 60 GPa) and the fed cracks reach the stop height
    out = str(tmp_path)
    wall, par = horizontal.run(out, 3, E0=10e9, pot="huang2013_calibrated")
    assert par["syy"] == pytest.approx(80e6 / (10e9 / 1.6), rel=1e-9)
    br = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    assert len(br) > 20
    assert np.all(br[:, 6] >= 0.0)
    assert np.mean(br[:, 5] < horizontal.HP) < 0.1
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    assert horizontal.ended(st[st[:, 0] > 0]) == "stop height"
