"""The vertical-well scene (examples/vertical_well) on a small sample, fix hfrac/flow's
cavitation floor and wellbore storage, and the pattern measures of hfrac.fracture."""
import json
import math
import os
import re
import shutil
import sys

import numpy as np
import pytest

from conftest import TOP, refused

sys.path.insert(0, os.path.join(TOP, "examples", "vertical_well"))
import vertical  # noqa: E402

from hfrac import fracture  # noqa: E402

WIDTH = 40.0


def scene(tmp, name, seed=2, np_=1, **extra):
    """The high case on a 40 x 40 sample, stopped once a break lies 14 from the well."""
    out = os.path.join(str(tmp), name)
    v = {"rstop": 14}
    v.update(extra)
    wall, par = vertical.run_case(out, "high", WIDTH, seed, np_=np_, steps=80, extra=v)
    return out, par


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    return scene(tmp_path_factory.mktemp("vw"), "cav")


def pores_min_max(out):
    lo, hi = [], []
    prefix = os.path.join(out, "frames", "pores")
    for s in fracture.frames(prefix):
        p = fracture.Frame(prefix, s).pores[:, 2]
        lo.append(p.min())
        hi.append(p.max())
    return min(lo), max(hi)


def test_cavitation_floor_holds_and_fluid_balances(small):
    out, par = small
    lo, hi = pores_min_max(out)
    # the pins hold the floor (0) to 1e-8 of the node's diagonal: far below the pressures
    assert lo > -1e-6 * hi
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    inj, stored, frac = st[:, 2], st[:, 3], st[:, 4]
    # no outflow: injected = matrix and wellbore storage + fluid in fractures (voids excluded)
    assert np.max(np.abs(inj - stored - frac)) <= 1e-9 * inj.max()
    log = open(os.path.join(out, "log.lammps")).read()
    tail = log.split("cavitation:")[-1].split("\n")[0]
    nodes, void = int(tail.split()[0]), float(tail.split("lag)")[1].split()[0])
    assert nodes > 0 and void > 0.0
    # the wellbore storage: until the first break the pressure is the injected volume over
    # the well's area (c_f = c_T)
    before = st[st[:, 5] == 0]
    area = math.pi * vertical.RW ** 2
    assert np.allclose(before[:, 1], before[:, 2] / area, rtol=1e-9)


def test_without_the_floor_tip_pores_go_to_suction(tmp_path):
    out, _ = scene(tmp_path, "nocav", cav="no")
    lo, hi = pores_min_max(out)
    # a tension in the fluid of a sizeable fraction of the wellbore pressure (measured -0.7)
    assert lo < -0.2 * hi


def test_the_papers_staggered_scheme_ends_in_an_avalanche(tmp_path, small):
    """vertical.py --scheme paper: the flow solved once per step, no floor, eq. 10's force. The
    fracture volume a relaxation opens is seen by the flow only in the next step: the pressures
    swing, and the run ends in an avalanche (measured at 40 x 40, seed 2: 39 beams by step 21,
    51 more in step 22, a boundary disc pushed out of the box; before this fix LAMMPS stopped
    with "Bond atoms missing"). The coupled scheme grows its fracture by at most 11 of its 42
    beams in a step (the same packing)."""
    out = os.path.join(str(tmp_path), "paper")
    v = dict(vertical.SCHEMES["paper"], rstop=14)
    with pytest.raises(RuntimeError) as e:
        vertical.run_case(out, "high", WIDTH, 2, steps=80, extra=v)
    assert "ERROR: Fix hfrac/" in str(e.value), str(e.value)[-2000:]
    br = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    last = br[:, 0].max()
    assert (br[:, 0] == last).sum() > (br[:, 0] < last).sum()
    cb = fracture.read_breaks(os.path.join(small[0], "breaks.txt"))
    per_step = np.unique(cb[:, 0], return_counts=True)[1]
    assert per_step.max() < 0.5 * len(cb)


def test_a_floor_below_every_pressure_changes_nothing(tmp_path):
    a, _ = scene(tmp_path, "no", cav="no", rstop=8)
    b, _ = scene(tmp_path, "low", cav=-1.0, rstop=8)
    ba = fracture.read_breaks(os.path.join(a, "breaks.txt"))
    bb = fracture.read_breaks(os.path.join(b, "breaks.txt"))
    assert len(ba) == len(bb) and np.array_equal(ba[:, 1:3], bb[:, 1:3])
    sa = fracture.read_steps(os.path.join(a, "steps.txt"))
    sb = fracture.read_steps(os.path.join(b, "steps.txt"))
    assert np.allclose(sa[:, 1], sb[:, 1], rtol=1e-9, atol=0)


def test_scene_measures_and_pictures(small):
    out, par = small
    res = vertical.analyse(out, "high", WIDTH, 2, 1.0, par)
    vertical.pictures(out, res)
    p = res["pattern"]
    # stopped at the first step with a disc that lost a bond beyond 14 from the well; the
    # pattern's radius (bond midpoints) lies within half a bond (0.7) of that disc's distance
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    assert st[-2, 7] <= 14.0 < st[-1, 7]
    assert abs(p["radius"] - st[-1, 7]) < 0.7
    # a crack from the well: tips at least two (its ends), length at least its radius
    assert p["tips"] >= 2 and p["length"] > p["radius"]
    assert 0.0 < p["max_aperture"] < 0.5
    # apertures fall with distance from the well (the first ring against the last)
    ring = p["aperture_by_distance"]
    assert ring[0]["aperture"] > ring[-1]["aperture"]
    # breakdown: the wall fails above the confinement (2 S for a hole in hydrostatic
    # compression: the hoop stress at the wall is p - 2 S) and below 2 S plus a few times the
    # lattice's tensile strength (1.5e-3 to 2.2e-3, examples/uniaxial)
    assert 2 * vertical.S_CONF < res["pressures"]["breakdown"] < 2 * vertical.S_CONF + 6e-3
    assert 0.0 < res["efficiency"]["final"] <= 1.0
    # the fixes' wall times, parsed from the log's end-of-run lines (a new field in them left
    # the flow's time NaN once)
    for k in ("loop_s", "relax_s", "flow_s"):
        assert 0.0 < res[k] < res["loop_s"] + 1.0, (k, res[k])
    for f in ("pattern.png", "history.png", "result.json"):
        assert os.path.getsize(os.path.join(out, f)) > 0
    vtk = os.listdir(os.path.join(out, "vtk"))
    assert any(v.endswith("_fractures.vtu") for v in vtk)
    import meshio
    m = meshio.read(os.path.join(out, "vtk", [v for v in vtk if v.endswith("_fractures.vtu")][0]))
    assert len(m.cells_dict["line"]) > 0


def test_looser_tolerances_break_the_same_beams_within_the_coupling_tolerance(small, tmp_path):
    # README, Error against run time: fix hfrac/relax tol 1e-6 and couple tol 1e-3 instead of
    # 1e-8 and 1e-6. The coupling's test bounds the change of the pressures between its last
    # iterates by 1e-3 of the largest, so the wellbore pressure may differ by about that.
    out, par = small
    vertical.analyse(out, "high", WIDTH, 2, 1.0, par)
    loose, par2 = scene(tmp_path, "loose", tol=1e-6, couple="1e-3 100")
    vertical.analyse(loose, "high", WIDTH, 2, 1.0, par2)
    d = fracture.against(loose, out)
    assert d["same_breaks"] and d["first_different_break"] is None
    assert d["wellbore_pressure"] < 1e-3
    assert d["length"] < 1e-3    # the same broken beams: the same graph, about the same shape
    assert d["max_aperture"] < 1e-3
    assert fracture.against(out, out) == {"same_breaks": True, "first_different_break": None,
                                          "wellbore_pressure": 0.0, "length": 0.0,
                                          "max_aperture": 0.0}
    # a break sequence that differs is found at its first different beam
    rows = [l for l in open(os.path.join(loose, "breaks.txt")) if not l.startswith("#")]
    with open(os.path.join(loose, "breaks.txt"), "w") as f:
        f.writelines(rows[:1] + rows[2:3] + rows[1:2] + rows[3:])
    d = fracture.against(loose, out)
    assert not d["same_breaks"] and d["first_different_break"] == 2


def test_against_compares_a_run_of_another_time_step_at_the_same_times(small, tmp_path):
    # a run whose steps are every other step of the reference (twice its time step, the same
    # pressures at those times): against compares the reference's pressures with the run's
    # linear interpolation, so the difference is the interpolation's error at the skipped
    # steps, not the pressures of other times (row by row, the first row of the run, t = 2 dt,
    # met the reference's t = dt)
    out, par = small
    if not os.path.exists(os.path.join(out, "result.json")):
        vertical.analyse(out, "high", WIDTH, 2, 1.0, par)
    coarse = os.path.join(str(tmp_path), "coarse")
    os.makedirs(coarse)
    for f in ("breaks.txt", "result.json"):
        shutil.copy(os.path.join(out, f), coarse)
    s = fracture.read_steps(os.path.join(out, "steps.txt"))
    np.savetxt(os.path.join(coarse, "steps.txt"), s[::2])
    t, p = s[:, 0], s[:, 1]
    m = len(s) - 1 if len(s) % 2 == 0 else len(s)    # the reference's times the run reaches
    mid = 0.5 * (p[0:m - 2:2] + p[2:m:2])             # the interpolation at the skipped steps
    expect = np.max(np.abs(mid - p[1:m - 1:2])) / np.max(np.abs(p[:m]))
    assert np.allclose(t[1:m - 1:2], 0.5 * (t[0:m - 2:2] + t[2:m:2]))    # equal steps
    d = fracture.against(coarse, out)
    assert d["same_breaks"]
    assert d["wellbore_pressure"] == pytest.approx(expect, rel=1e-12, abs=1e-15)


def test_the_scene_on_two_ranks_breaks_the_same_beams(small, tmp_path):
    out, _ = small
    two, _ = scene(tmp_path, "np2", np_=2)
    b1 = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    b2 = fracture.read_breaks(os.path.join(two, "breaks.txt"))
    assert len(b1) == len(b2) and np.array_equal(b1[:, :3], b2[:, :3])


class FakeFrame:
    """Pores and throats as a fix hfrac/flow dump holds them."""

    def __init__(self, nodes, edges, aperture=0.01):
        self.step, self.time = 1, 1.0
        self.pores = np.array([[x, y, 0.0, 1.0] for x, y in nodes])
        self.throats = np.array([[i + 1, i + 2, a, b, 1, aperture, 1.0] for i, (a, b) in
                                 enumerate(edges)], dtype=float)

    def broken(self):
        return self.throats


def test_graph_of_a_y_shaped_fracture():
    # three arms of 4 throats from a centre node 0
    nodes, edges = [(0.0, 0.0)], []
    for k in range(3):
        ang = 2 * math.pi * k / 3
        prev = 0
        for j in range(1, 5):
            nodes.append((j * math.cos(ang), j * math.sin(ang)))
            edges.append((prev, len(nodes) - 1))
            prev = len(nodes) - 1
    g = fracture.fracture_graph(FakeFrame(nodes, edges))
    deg = dict(g.degree())
    assert sorted(deg.values()).count(1) == 3 and max(deg.values()) == 3
    assert len(fracture.branches(g)) == 3
    assert sum(len(c) for c in fracture.branches(g)) == 12


def test_the_fed_fracture_leaves_out_microcracks():
    # a bi-wing from the well (node 6, past the 6 pores: two arms of 2 throats) and beside it an
    # isolated microcrack of one throat: 4 tips in all, 2 of them on the fed fracture
    frame = FakeFrame([(1.0, 0.0), (2.0, 0.0), (-1.0, 0.0), (-2.0, 0.0), (1.5, 1.5), (1.5, 2.5)],
                      [(6, 0), (0, 1), (6, 2), (2, 3), (4, 5)])
    mids = [(0.5, 0.1), (1.5, -0.1), (-0.5, 0.1), (-1.5, -0.1), (1.6, 2.0)]
    br = np.array([[1, k + 1, k + 2, 1.0, x, y, 0.0, 0.0, k + 1] for k, (x, y) in enumerate(mids)])
    m = fracture.pattern(frame, br, (0.0, 0.0))
    assert (m["tips"], m["fed_tips"]) == (4, 2)
    assert (m["fed_throats"], m["fed_branch_points"]) == (4, 0)


def test_box_dimension_of_a_line_and_a_plane():
    # over one decade of box sizes (2 to 25 on a set 100 across) the count of a line is
    # L / s + 1, not L / s: the extra box biases the slope by up to about s_max / L (0.25) at
    # the large boxes, 0.06 over the fit; a plane's (L / s + 1)^2 by twice that
    line = np.column_stack([np.linspace(0, 100, 2001), np.zeros(2001)])
    D, _, _ = fracture.box_dimension(line, 2.0, 25.0)
    assert abs(D - 1.0) < 0.1
    g = np.arange(0, 100, 0.5)
    plane = np.array([(x, y) for x in g for y in g])
    D, _, _ = fracture.box_dimension(plane, 2.0, 25.0)
    assert abs(D - 2.0) < 0.2
    # and a line against a plane: the two differ by 1 within those biases
    assert 0.8 < D - fracture.box_dimension(line, 2.0, 25.0)[0] < 1.2


@pytest.mark.parametrize("argv, says", [
    (["--steps", "0"], "--steps, --np and --seeds must be at least 1"),
    (["--seeds", "1", "0"], "--steps, --np and --seeds must be at least 1"),
    (["--dt", "-0.5"], "--dt positive"),
    (["--width", "3"], "--width above the well's diameter 4"),
    (["--against", "/nonexistent"], "--against: /nonexistent/high_s1 has no breaks.txt"),
    (["--cases", "medium"], "argument --cases: invalid choice: 'medium'"),
    (["--Km", "0"], "--Km must be a positive number"),
    (["--hold", "tight"], '--hold must be free, hold or "tether K"'),
])
def test_bad_options_stop_with_one_line_before_any_run(argv, says, tmp_path, capsys):
    refused(vertical.main, argv + ["--out", str(tmp_path)], says, capsys, str(tmp_path))


def test_hold_and_loose_replace_the_schemes_settings(tmp_path):
    # both are among the scheme's settings (SCHEMES); given twice to dict(), either option
    # was a TypeError before any run
    out = os.path.join(str(tmp_path), "opts")
    vertical.main(["--width", "30", "--steps", "1", "--hold", "tether 0.01", "--loose", "wall",
                   "--out", out])
    log = open(os.path.join(out, "high_s1", "log.lammps")).read()
    assert re.search(r"^fix qs .* loose tether 0\.01 ", log, re.M)
    assert re.search(r"^fix flow .* loose wall ", log, re.M)


@pytest.mark.parametrize("argv, says", [
    (["--steps", "0"], "--steps and --seed must be at least 1"),
    (["--width", "4"], "--width above the well's diameter 4"),
])
def test_the_python_driver_refuses_bad_options(argv, says, tmp_path, capsys):
    sys.path.insert(0, os.path.join(TOP, "examples", "vertical_well"))
    import python_driver
    refused(python_driver.main, argv + ["--out", str(tmp_path)], says, capsys, str(tmp_path))


def test_a_run_shorter_than_the_dump_interval_is_measured(tmp_path):
    # 3 steps, before the first break (at t = 8 on this packing at 100 x 100; here 40 x 40) and
    # before the 10-step dump: the run's last step is dumped and measured; no breakdown
    out = os.path.join(str(tmp_path), "short")
    vertical.main(["--width", str(WIDTH), "--seeds", "2", "--steps", "3", "--out", out])
    res = json.load(open(os.path.join(out, "high_s2", "result.json")))
    assert res["steps"] == 3 and res["frame_step"] == 3 and res["broken"] == 0
    assert math.isnan(res["pressures"]["breakdown"]) and math.isnan(res["s_per_broken_beam"])
    # the well is sealed: the injected fluid is in the wellbore's storage and the matrix only
    assert res["pressures"]["max"] > 0.0


def test_the_python_driver_runs_the_scene(tmp_path):
    import subprocess
    from hfrac.run import clean_env
    out = tmp_path / "py"
    p = subprocess.run([sys.executable, os.path.join(TOP, "examples", "vertical_well", "python_driver.py"),
                        "--width", "40", "--seed", "2", "--out", str(out)],
                       capture_output=True, text=True, env=clean_env(), timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.load(open(out / "result.json"))
    br = fracture.read_breaks(str(out / "breaks.txt"))
    assert len(br) > 0
    # it stopped at the first step with a break beyond 0.35 x 40 = 14 from the well, and the
    # run 0 at the end wrote that step's frame: the pattern is measured there
    st = np.loadtxt(out / "steps.txt", ndmin=2)
    assert st[-2, 7] <= 14.0 < st[-1, 7]
    assert res["pattern"]["step"] == len(st) and res["pattern"]["broken"] == len(br)


def test_a_sealed_well_is_reported():
    # the high case a decade below its K_m on packing 4 (60 x 60, loose wall): at t = 200 the
    # wellbore holds 9.48 of the 10.27 injected (92 %) at a pressure of 0.754; the scene's runs hold
    # 11-43 % (high on packing 1: 24 %); a run that reaches its stop radius right after
    # breakdown (the high case at K_m 0.1 on packing 6, t = 2.5) holds most of it, at 9.5e-3
    def res(wellbore, injected, p):
        return {"efficiency": {"wellbore": wellbore, "injected": injected},
                "wellbore_pressure": {"p": [0.0, p]}}
    msg = vertical.sealed_well(res(9.48, 10.27, 0.754))
    assert msg.startswith("92 % of the injected fluid") and "754 times" in msg
    assert vertical.sealed_well(res(0.24, 1.0, 4.7e-3)) is None
    assert vertical.sealed_well(res(0.9, 1.0, 9.5e-3)) is None
    assert vertical.sealed_well(res(0.0, 0.0, 0.0)) is None


def test_a_relaxation_that_crept_converges_with_a_new_matrix(tmp_path):
    """A decade below the scene's K_m (vertical.py --Km 0.1), the low-viscosity case on the
    60 x 60 packing seed 7: in step 7, after 74 breaks, a relaxation's Newton steps crept at
    residual 0.53, each lower by 0.01-0.3 % (the disc of the largest residual held by 2 beams
    under a pressure force of 2.45 f_ref), and the run stopped at maxiter 50; with the damped
    steps after creeping steps (doc: fix hfrac/relax, Creeping steps) it needed 81 iterations.
    The creeping began after a step of the matrix of an earlier state that no halving made lower
    had sent the relaxation into damped steps judged by the potential. With that matrix assembled
    anew at the state instead (doc: fix hfrac/relax, Newton) the relaxation does not creep: at
    maxiter 50 the run goes through step 7, every relaxation at its tolerance (else it stops),
    no damped step taken, and the fluid balances. The path is that of loose wall (the scene's
    default was then): with loose open the run reaches its stop radius at step 5."""
    out = os.path.join(str(tmp_path), "creep")
    vertical.run_case(out, "lowvisc", 60.0, 7, steps=7, extra={"maxiter": 50, "loose": "wall"},
                      K_m_high=0.1)
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    assert st[-1, 0] == pytest.approx(7 * 0.5)
    assert st[-1, 5] > 136    # the 136 beams of step 6, and step 7's avalanche
    with open(os.path.join(out, "log.lammps")) as f:
        log = f.read()
    m = re.findall(r"(\d+) damped Newton steps \((\d+) times after creeping Newton steps\), "
                   r"(\d+) steps of an earlier matrix retried with a new one, "
                   r"(\d+) relaxations stopped above tol", log)[-1]
    assert m == ("0", "0", m[2], "0") and int(m[2]) >= 1, m
    inj, stored, frac = st[:, 2], st[:, 3], st[:, 4]
    assert np.max(np.abs(inj - stored - frac)) <= 1e-9 * inj.max()


@pytest.fixture(scope="module")
def s3(tmp_path_factory):
    """The high case on the 100 x 100 packing seed 3 to step 34 (about 35 s each), with the
    split alone (fix hfrac/flow monolithic no) at couple maxiter 100 (the default) and 400,
    and with the default monolithic rescue at maxiter 100."""
    top = str(tmp_path_factory.mktemp("s3"))
    runs = {}
    for mi in (100, 400):
        out = os.path.join(top, f"s3_{mi}")
        vertical.run_case(out, "high", 100.0, 3, steps=34,
                          extra={"couple": f"1e-6 {mi}", "mono": "no"})
        runs[mi] = out
    out = os.path.join(top, "s3_rescue")
    vertical.run_case(out, "high", 100.0, 3, steps=34)
    runs["rescue"] = out
    return runs


def log_counts(out):
    with open(os.path.join(out, "log.lammps")) as f:
        log = f.read()
    return {k: int(re.findall(pat, log)[-1]) for k, pat in
            (("most", r"at most (\d+) in one sequence"), ("cuts", r"(\d+) step cuts"),
             ("damped", r"(\d+) damped, "), ("cand", r"(\d+) candidates of the floor"))}


def test_the_coupling_converges_where_a_void_fills_next_to_a_free_node(s3):
    """The high case on the 100 x 100 packing seed 3 stopped at step 31 with the coupling error:
    a Newton step blind to the cavitation floor took a node next to a filling void below it and
    the next solve freed it again (doc: Coupling). With the floor in the step it runs on."""
    out = s3[100]
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    assert st[-1, 0] == pytest.approx(34 * 0.5)
    assert st[-1, 5] > 38    # the fracture grows on (38 broken beams at steps 29-30)
    # every sequence converged within couple maxiter (else the run stops), the floor held and
    # the fluid balances with the voids
    inj, stored, frac = st[:, 2], st[:, 3], st[:, 4]
    assert np.max(np.abs(inj - stored - frac)) <= 1e-9 * inj.max()
    lo, hi = pores_min_max(out)
    assert lo > -1e-6 * hi
    assert log_counts(out)["cand"] > 0    # the step with the floor was taken


def test_a_stalled_coupling_starts_again_and_converges(s3):
    """Step 31 of that run (its breaks 39-44) is the hardest sequence of the scene: with couple
    maxiter 400 its Newton steps stall in the first half, it starts again from its entry
    pressures and, damped where they stall (doc: Coupling), converges in the second half
    (measured: 279 solves, 43 damped), without a cut step."""
    c = log_counts(s3[400])
    assert c["most"] > 200 and c["damped"] > 0 and c["cuts"] == 0
    st = fracture.read_steps(os.path.join(s3[400], "steps.txt"))
    assert st[-1, 0] == pytest.approx(34 * 0.5)
    inj, stored, frac = st[:, 2], st[:, 3], st[:, 4]
    assert np.max(np.abs(inj - stored - frac)) <= 1e-9 * inj.max()


def test_the_monolithic_rescue_falls_back_to_the_cut_where_it_cannot_follow(s3):
    """With the default monolithic rescue the sequence of step 31 that spends maxiter 100
    solves goes on with the pressures following the geometry (doc fix_hfrac_flow: Monolithic).
    There a void fills next to a free node at the cavitation floor, whose pin comes and goes
    along the Newton steps, and that relaxation stops above tol (measured: after 47 coupled
    Newton steps); it is relaxed again under the pressures held fixed and the step is cut as
    by the split alone: the run is the split's, the same beams in the same order and wellbore
    pressures equal to the coupling's tolerance (couple tol 1e-6 of the largest pressure)."""
    out, ref_out = s3["rescue"], s3[100]
    with open(os.path.join(out, "log.lammps")) as f:
        log = f.read()
    m = re.findall(r"monolithic rescue: (\d+) steps relaxed with the pressures following the "
                   r"geometry, \d+ flow solves in their force evaluations, \d+ coupled Newton "
                   r"steps, (\d+) relaxations that stopped above tol", log)
    assert m and int(m[-1][0]) >= 1 and int(m[-1][1]) >= 1, log[-2000:]
    assert log_counts(out)["cuts"] == log_counts(ref_out)["cuts"] > 0
    b1 = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    b2 = fracture.read_breaks(os.path.join(ref_out, "breaks.txt"))
    assert len(b1) == len(b2) and np.array_equal(b1[:, :3], b2[:, :3])
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    ref = fracture.read_steps(os.path.join(ref_out, "steps.txt"))
    assert np.max(np.abs(st[:, 1] - ref[:, 1])) <= 1e-5 * ref[:, 1].max()
    inj, stored, frac = st[:, 2], st[:, 3], st[:, 4]
    assert np.max(np.abs(inj - stored - frac)) <= 1e-9 * inj.max()


def test_a_cut_step_gives_the_answer_of_the_whole_step(s3, tmp_path):
    """A sequence that does not converge in maxiter solves starts again over half its time
    (step cutting, doc: Coupling). With the default maxiter 100, step 31 of the run above is cut
    (twice: in sub-steps of dt/4); with maxiter 400 it converges whole. The cut run must give
    the whole step's answer to within the time discretisation error (at dt/2 the wellbore
    pressure moves by about 3 % and the broken beams by up to 5), with the fluid balance exact
    and the time of each step kept, and the same breaks on two ranks."""
    out, ref_out = s3[100], s3[400]
    c = log_counts(out)
    assert c["cuts"] > 0 and c["most"] <= 100
    ref = fracture.read_steps(os.path.join(ref_out, "steps.txt"))
    st = fracture.read_steps(os.path.join(out, "steps.txt"))
    assert len(st) == len(ref)
    assert np.array_equal(st[:, 0], ref[:, 0])    # each step ends at its own time
    inj, stored, frac = st[:, 2], st[:, 3], st[:, 4]
    assert np.max(np.abs(inj - stored - frac)) <= 1e-9 * inj.max()
    assert np.allclose(inj, ref[:, 2], rtol=1e-12)    # the step's injection, whatever the cuts
    # well within the dt/2 differences (measured: 0.77 % of the largest pressure, at step 31,
    # and the same beams at every step; a cut run whose later sequences of a step integrated
    # only its last sub-step differed by 4 % and by 2 beams on an earlier version's scene)
    assert np.max(np.abs(st[:, 1] - ref[:, 1])) <= 0.01 * ref[:, 1].max()
    assert np.max(np.abs(st[:, 5] - ref[:, 5])) <= 1
    # on two ranks the rounding of the sums over ranks may move where sequences end next to
    # maxiter; the same beams break in the same order
    two = os.path.join(str(tmp_path), "s3_np2")
    vertical.run_case(two, "high", 100.0, 3, np_=2, steps=34, extra={"mono": "no"})
    b1 = fracture.read_breaks(os.path.join(out, "breaks.txt"))
    b2 = fracture.read_breaks(os.path.join(two, "breaks.txt"))
    assert len(b1) == len(b2) and np.array_equal(b1[:, :3], b2[:, :3])
