"""fix hfrac/flow: verification against closed-form solutions (examples/flow/verify.py), the
coupled loop, forces, restart and errors."""
import math
import os
import re
import sys

import numpy as np
import pytest

from conftest import TOP, header, lammps_error, read_dump_atoms, run_lmp

sys.path.insert(0, os.path.join(TOP, "examples", "flow"))
import verify  # noqa: E402


def test_theis(tmp):
    # pressure at radii 5-15 and times 2.5-10 against the line source, annulus means
    r = verify.theis(str(tmp), dt=0.02)
    assert r["pores"] > 20000
    assert r["max_error"] < 0.03, r["errors"]


def test_erfc(tmp):
    r = verify.erfc(str(tmp))
    assert r["max_error"] < 0.03, r["errors"]


def test_cubic_law(tmp):
    r = verify.cubic(str(tmp))
    assert r["broken"] == 79
    assert r["error"] < 0.01, r
    # steady state: what enters leaves
    assert r["in_out"] < 1e-4, r


def test_mass_balance_while_fracturing(tmp):
    # injected - outflow - matrix storage against the fracture volume of the discs' relaxed
    # positions (not the one the solve accounted for, whose balance is the linear residual by
    # construction): the coupling iteration to couple tol 1e-6 leaves the fracture volume off by
    # about tol of itself, at most the step's largest term: below 1e-5 (measured 2.8e-8)
    r = verify.balance(str(tmp))
    assert r["broken"] >= 10, r    # the well fractures
    assert r["max_geo_error"] < 1e-5, r
    assert r["max_step_error"] < 1e-8, r    # and the linear solves reach their tolerance


def test_coupling_closes_the_balance_with_the_geometry(tmp):
    # The balance with the fracture volume of the relaxed positions (not the volume the solve
    # accounted for) is the coupling error. Iterated to couple tol 1e-6 on pressures and
    # apertures, the fracture volume is off by about tol of itself, and the fracture volume
    # change is at most the step's largest term: below 1e-5. Staggered (couple no), the volume a
    # relaxation opens is missing from the step's balance: of the order of the step's terms
    # (measured 0.37 on this packing).
    r = verify.balance(str(tmp), name="coupled")
    assert r["broken"] >= 10, r
    assert r["max_step_error"] < 1e-8, r
    assert r["max_geo_error"] < 1e-5, r
    assert r["couple_solves"] > 0
    # the paper's scheme, without the floor: it fails at step 42
    s = verify.balance(str(tmp), name="staggered", couple="no", steps=40, cav="no")
    assert s["couple_solves"] == 0
    assert s["max_geo_error"] > 1e-2, s


@pytest.mark.parametrize("seed", [1, 2])
def test_coupling_converges_where_the_staggered_scheme_fails(tmp, seed):
    # in.well on packings 1 and 2 (60 steps): staggered (the paper's scheme, no cavitation
    # floor), the wellbore pressure oscillates with a growing amplitude and a relaxation under
    # the resulting forces fails (steps 29 and 32); iterated, every step converges, in a few
    # coupling solves per sequence (measured at most 5 and 5; the plain fixed point diverges,
    # the secant compliance alone needs 9-13), and the balance with the relaxed geometry holds
    # (measured 1.4e-7 and 6.0e-8; 0.018 on packing 2 when the linearised volume of a node at
    # the cavitation floor took its secant compliance times its pin's leak)
    r = verify.balance(str(tmp), seed=seed, name=f"coupled{seed}")
    assert r["couple_most"] <= 10, r["couple_most"]
    assert r["max_geo_error"] < 1e-5, r
    # no alternation from step to step: a break drops the wellbore pressure for a step (two
    # sign changes of its increment in a row), the staggered oscillation changes it every step
    flip = np.diff(np.sign(np.diff(np.array(r["p_well"])))) != 0
    run = longest = 0
    for f in flip:
        run = run + 1 if f else 0
        longest = max(longest, run)
    assert longest <= 2, r["p_well"]
    with pytest.raises(RuntimeError, match="relaxation at step"):
        verify.balance(str(tmp), seed=seed, name=f"staggered{seed}", couple="no", cav="no")


@pytest.mark.parametrize("seed,q,steps", [(3, 1.5e-3, 20), (9, 3e-3, 3)])
def test_well_at_ten_and_twenty_times_its_rate(tmp, seed, q, steps):
    # in.well at 10 and 20 times its injection rate: a crack next to the well opens faster
    # than fluid follows. With the cavitation floor (in.well's default) it holds a void there,
    # every relaxation converges and the balance with the relaxed geometry holds to the
    # coupling's accuracy (measured 5e-9 and 6e-9; 8e-5 and, with the void's accounting
    # alone, 8e-4 on packing 9, from a secant compliance of 6e5 over a pin's leak). Measured on
    # packings 1-10, 60 steps: every run goes through, 265-543 broken beams, balance at most
    # 1.6e-7.
    r = verify.balance(str(tmp), seed=seed, q=q, steps=steps, name=f"fast{seed}")
    assert r["broken"] >= 100, r    # an avalanche in the first steps
    assert r["max_geo_error"] < 1e-5, r
    assert r["max_step_error"] < 1e-8, r


def test_well_at_ten_times_its_rate_needs_the_floor(tmp):
    # (the split alone, fix hfrac/flow monolithic no; with the default rescue the run goes on,
    # the test after this one)
    # without the floor the crack's pores are sucked to a suction (the warning: 0.41 times the
    # largest pressure), and the run stops in step 1. Before the relaxation's damped steps
    # after creeping Newton steps (doc: fix hfrac/relax), the coupling's iterates pushed a disc
    # past what its beams carry and a relaxation stopped above its tolerance (3.4e-8 against
    # tol 1e-8); now the relaxations converge and the coupling cycles between the crack open and
    # shut (changes of 0.80 of the pressures after 100 solves and 6 cuts), as it did before with
    # the relaxation's maxiter at 100 (doc: fix hfrac/flow, Coupling). Once the linear
    # responses were solved over their reach (doc: fix hfrac/relax, Linear response; the same
    # values to rounding), the coupling's path reached a relaxation judged by the potential that
    # crept from 2.7e-7 to 3.2e-8 in 22 iterations and stopped at in.well's maxiter 30: its full
    # Newton steps (to 4e-12) were refused on the rounding of the potential, until the line
    # search judged by the potential only above that rounding (doc: fix hfrac/relax)
    with pytest.raises(RuntimeError) as e:
        verify.balance(str(tmp), seed=3, q=1.5e-3, steps=2, name="nofloor", cav="no", mono="no")
    assert re.search(r"(relaxation|coupling with the relaxation did not converge) at step 1",
                     str(e.value))
    assert "suction of" in str(e.value)
    # the error names the throat that swings: open at one solve, shut at the next, in most of
    # the last sequence's solves (measured: 92 of 100, between 1e-4 and 0.149; 89 of 100 now)
    m = re.search(r"largest change of aperture was in (\d+) of the last (\d+) solves at the "
                  r"broken throat of atoms \d+ and \d+ near \(\S+, \S+\), its aperture "
                  r"between (\S+) and (\S+?)[ ,(]", str(e.value))
    assert m, str(e.value)
    count, solves, bmin, bmax = int(m[1]), int(m[2]), float(m[3]), float(m[4])
    assert count > solves / 2 and bmax > 10 * bmin, m[0]


def test_monolithic_relaxation_runs_where_the_split_swings(tmp):
    # the case above (in.well at 10 times its rate without the cavitation floor, packing 3):
    # the split stops in step 1 after its 6 cuts, a throat swinging between shut and open.
    # With fix hfrac/flow monolithic the relaxation's pressures follow the geometry (doc:
    # Monolithic): rescue (from the sequence that spent maxiter on) and yes (every relaxation)
    # both run through, and reach the same coupled answer: the same beams in the same order
    # (measured 145), the wellbore pressures equal to the coupling's tolerance (couple tol 1e-6
    # of the largest pressure; measured 2e-9). yes solves the flow at each step's final
    # geometry, so its balance with the geometry is the solve's rounding (measured 2e-15;
    # the split's is about couple tol), and each coupling sequence is the one solve that checks
    # it
    yes = verify.balance(str(tmp), seed=3, q=1.5e-3, steps=2, name="yes", cav="no", mono="yes")
    rescue = verify.balance(str(tmp), seed=3, q=1.5e-3, steps=2, name="rescue", cav="no",
                            mono="rescue")
    assert yes["broken"] >= 100 and yes["breaks"] == rescue["breaks"], (yes["broken"],
                                                                         rescue["broken"])
    p_yes, p_rescue = np.array(yes["p_well"]), np.array(rescue["p_well"])
    assert np.allclose(p_yes, p_rescue, rtol=0, atol=1e-5 * p_yes.max()), (p_yes, p_rescue)
    assert yes["max_geo_error"] < 1e-12 and yes["couple_most"] == 1, yes
    log = open(tmp / "rescue" / "log.lammps").read()
    m = re.findall(r"monolithic rescue: (\d+) steps relaxed with the pressures following", log)
    assert m and int(m[-1]) >= 1, log[-2000:]    # the last run's line (not run 0's)


def test_monolithic_falls_back_to_the_split_where_its_relaxation_stops(tmp):
    # in.well at 20 times its rate on packing 4, 60 steps: a relaxation of monolithic yes stops
    # above tol in step 1 (a disc held by one beam under 11.6 f_ref of pressure force, where
    # the damped steps, which do not see the flow, find no decrease); it is relaxed again under
    # the pressures held fixed and the step goes on with the split. The run breaks the same
    # beams in the same order as the split alone (measured 349), and the balance with the
    # geometry stays at the coupling's tolerance (the split's 1e-8)
    yes = verify.balance(str(tmp), seed=4, q=3e-3, steps=60, name="yes", mono="yes")
    split = verify.balance(str(tmp), seed=4, q=3e-3, steps=60, name="no", mono="no")
    assert yes["breaks"] == split["breaks"] and yes["broken"] >= 300, (yes["broken"],
                                                                       split["broken"])
    assert yes["max_geo_error"] < 1e-6, yes
    log = open(tmp / "yes" / "log.lammps").read()
    m = re.findall(r"(\d+) relaxations that stopped above tol and were relaxed again", log)
    assert m and int(m[-1]) >= 1, log[-2000:]


def test_confined_well_holds_the_stress_while_fracturing(tmp):
    # examples/flow/in.well_stress: confined by tractions of sxx 1e-3, syy 2e-3 (fix
    # hfrac/confine), reached in the setup relaxation before injection: the sample average of
    # the skeleton stress is the prescribed one to the strain (dead loads on the reference
    # geometry, strain ~2e-3: 0.5 %); then the well fractures the confined rock over 30 steps
    # without a loaded boundary disc coming loose (which would stop the run)
    wd = tmp / "stress"
    net, data = verify.packing(str(wd), 30.0, 30.0, 3, holes=[("circle", 15.0, 15.0, 2.0)])
    text = f"variable data index {data}\nvariable steps index 30\n" + \
        open(os.path.join(TOP, "examples", "flow", "in.well_stress")).read()
    verify.run(str(wd), text)
    rows = np.loadtxt(wd / "stress.txt", comments="#", ndmin=2)
    assert rows[0, 2] == pytest.approx(1e-3, rel=5e-3) and rows[0, 3] == pytest.approx(2e-3, rel=5e-3)
    assert rows[-1, 1] >= 10, rows[-1]
    # at every step the skeleton, the pressure forces and the held discs together carry the
    # prescribed stress (equilibrium of every disc under the tractions: they stay applied)
    assert np.allclose(rows[:, 2] + rows[:, 4] + rows[:, 6], 1e-3, rtol=5e-3)
    assert np.allclose(rows[:, 3] + rows[:, 5] + rows[:, 7], 2e-3, rtol=5e-3)
    assert np.all(rows[:, 8:10] == 0.0)    # no surround
    assert np.all(rows[:, 2] > 0) and np.all(rows[:, 3] > 0)    # still compressed


def test_confined_well_at_ten_times_its_rate_needs_the_surround(tmp):
    # in.well_stress at 10 times its rate on packing 1: the crack crosses the 30 x 30 sample in
    # step 1, and the tractions alone cannot hold the cut sample (a disc pushed out of the box;
    # without the cavitation floor, loaded discs loose: the confinement's error). With the surround of the rock around it (fix hfrac/confine
    # surround 2G/R = 0.06, G = 0.52 and R the radius of the sample's area) the cut pieces stay
    # on its springs: the run goes on, and at every step the four parts of the average stress
    # (skeleton, pressure forces, held discs, surround) carry the prescribed one (to the
    # strain: 0.5 %), the surround's part growing as the sample opens; 1 and 2 ranks break the
    # same beams
    wd = tmp / "stress10"
    net, data = verify.packing(str(wd), 30.0, 30.0, 1, holes=[("circle", 15.0, 15.0, 2.0)])
    text = open(os.path.join(TOP, "examples", "flow", "in.well_stress")).read()
    head = f"variable data index {data}\nvariable q index 1.5e-3\nvariable cav index 0\n"
    with pytest.raises(RuntimeError, match="atom [0-9]+ left the box at step 1"):
        verify.run(str(wd), head + "variable steps index 2\n" + text)
    verify.run(str(wd), head + "variable steps index 6\nvariable surround index 0.06\n" + text)
    rows = np.loadtxt(wd / "stress.txt", comments="#", ndmin=2)
    assert len(rows) == 7 and rows[-1, 1] >= 100, rows[-1]    # broken beams
    assert np.allclose(rows[:, 2] + rows[:, 4] + rows[:, 6] + rows[:, 8], 1e-3, rtol=5e-3)
    assert np.allclose(rows[:, 3] + rows[:, 5] + rows[:, 7] + rows[:, 9], 2e-3, rtol=5e-3)
    assert rows[0, 8] == 0.0 and rows[-1, 8] < -1e-4    # it carries a part once the rock opens
    # the same breaks on 2 ranks (the springs are tied and applied by tag)
    br1 = np.loadtxt(wd / "breaks.txt", comments="#", ndmin=2)[:, :3]
    verify.run(str(wd), head + "variable steps index 6\nvariable surround index 0.06\n" + text, np_=2)
    br2 = np.loadtxt(wd / "breaks.txt", comments="#", ndmin=2)[:, :3]
    assert np.array_equal(br1, br2)


def mirror_flow_case(wd, half, force="yes"):
    """A 12 x 9 triangular lattice, symmetric about row 4, held on its left column, drained on
    its right edge (pressure 0), fed at two mirrored points (rate q each): flow, pressure forces
    and relaxation, coupled, two steps. The half model keeps rows 4..8 with its axis beams at half
    stiffness, one source, the axis discs' y and rotation held (fix hfrac/relax symmetry) and
    their pressure force halved and fitted with the pores reflected (fix hfrac/flow mirror)."""
    from hfrac import write_data
    from hfrac.packing import write_triangles
    from conftest import mirror_lattice
    os.makedirs(wd, exist_ok=True)
    nx, ny, m = 12, 9, 4
    h = math.sqrt(3) / 2
    net, btypes = mirror_lattice(nx, ny, m, half)
    net.box = (-2.0, nx + 2.0, -2.0, ny * h + 2.0)
    data = os.path.join(wd, "m.data")
    write_data(data, net, bond_types=btypes)
    write_triangles(data + ".triangles", net)
    coeff = "bond_coeff 1 kn 1.0 0 ratio 0.2 Phi 0.5"
    if half:
        coeff += "\nbond_coeff 2 kn 0.5 0 ratio 0.2 Phi 0.5"
    ya, x0, q = m * h, 6.0, 2e-3
    src = f"source {x0} {ya + 1.5 * h} {q}" + ("" if half else f" source {x0} {ya - 1.5 * h} {q}")
    return verify.run_header(data, "on on", bond_coeff=coeff, cutoff=4.5) + f"""
region left block INF 0.25 INF INF INF INF
region right block {nx - 1.2} INF INF INF INF INF
region axis block INF INF {ya - 0.01} {ya + 0.01} INF INF
group held region left
group mobile subtract all held
group axis region axis
group axisfree intersect axis mobile
fix flow all hfrac/flow lambda 1e-2 porosity 0.1 kmatrix 1e-6 fstore 0.03 tol 1e-12 &
    boundary right pressure 0.0 pores {data}.triangles {src} {'mirror axis y' if half else ''} &
    force {force}
run 0
fix qs mobile hfrac/relax tol 1e-10 break no {'symmetry axisfree y' if half else ''}
dump d all custom 2 m.dump id x y f_flow[1]
dump_modify d sort id format float %.17g
run 2
"""


@pytest.mark.parametrize("force", ["yes", "cell"])
def test_mirror_half_domain_matches_the_full_one(tmp, force):
    # the coupled half model (flow, pressure forces, relaxation) against the full one: the same
    # positions and disc pressures on rows 4..8 to far below the displacements; with force cell
    # the axis discs' half cells carry half the full cells' force along the axis, and the part
    # across it is the symmetry's
    for half in (False, True):
        wd = tmp / ("half" if half else "full")
        verify.run(str(wd), mirror_flow_case(str(wd), half, force))
    from conftest import read_dump_atoms
    a = read_dump_atoms(tmp / "full" / "m.dump")
    b = read_dump_atoms(tmp / "half" / "m.dump")
    h = math.sqrt(3) / 2
    top = a[a[:, 2] > 4 * h - 0.01]
    assert len(top) == len(b)
    from hfrac import triangular_lattice
    lattice = triangular_lattice(12, 9, periodic=(False, False)).xy
    moved = np.abs(a[:, 1:3] - lattice).max()
    assert moved > 1e-5, moved                          # the pressure moved the discs
    assert np.abs(b[:, 1:3] - top[:, 1:3]).max() < 1e-6 * moved
    assert np.abs(b[:, 3] - top[:, 3]).max() < 1e-9 * np.abs(top[:, 3]).max()
    assert np.abs(top[:, 3]).max() > 0.0


def test_contrast_and_time_step_extremes(tmp):
    r = verify.contrast(str(tmp))
    assert len(r["cases"]) == 8 * 7
    for c in r["cases"]:
        bound = 10 * c["cond"] * r["tol"]    # forward error of a solve to relative residual tol
        assert c["finite"], c
        # discrete maximum principle: boundaries at 0 and 1, initial 0.5
        assert c["p_min"] >= -bound and c["p_max"] <= 1 + bound, c
        assert c["diff_direct"] <= max(bound, 1e-14), c
        # every pore against an elimination independent of the fix (pressure range 1)
        assert c["diff_reference"] < 1e-9, c


def test_ranks_same_pressures(tmp):
    r = verify.ranks(str(tmp))
    # tol 1e-12 on systems of condition ~1e2: solutions agree to ~1e-10
    for np_, d in r["max_rel_diff"].items():
        assert d < 1e-9, (np_, d)


def test_coupled_break_sequence_ranks(tmp):
    # 30 steps: at step 27 a disc of this sample loses its last bond (a loose disc: fix
    # hfrac/relax must assemble its matrix anew, or round-off moves the disc)
    seqs = {}
    for np_ in (1, 2, 4):
        r = verify.balance(str(tmp), np_=np_, name=f"balance_np{np_}")
        seqs[np_] = r["breaks"]
        assert r["max_step_error"] < 1e-8
    assert len(seqs[1]) >= 10
    assert seqs[2] == seqs[1] and seqs[4] == seqs[1]


def test_pressure_force_linear_field(tmp):
    # steady linear pressure between x = 0 (p = 1) and x = 60 (p = 0): interior discs see
    # grad p = -1/L and the force -grad p * pi r^2
    net, data = verify.packing(str(tmp), 60.0, 20.0, 7)
    xmax = net.xy[:, 0].max()
    text = verify.header(data) + f"""timestep 1e12
region left block INF 1 INF INF INF INF
region right block {xmax - 1} INF INF INF INF INF
fix flow all hfrac/flow lambda 1 porosity 0.1 tol 1e-12 pores disc.data.triangles &
    boundary left pressure 1 boundary right pressure 0
dump d all custom 1 d.dump id x y radius fx fy f_flow[1] f_flow[2] f_flow[3]
dump_modify d sort id format float %.17g
run 1
"""
    verify.run(str(tmp), text)
    a = read_dump_atoms(tmp / "d.dump")
    # the effective edges: the boundary-edge midpoints, about one radius in
    inner = (a[:, 1] > 10) & (a[:, 1] < xmax - 10) & (a[:, 2] > 3) & (a[:, 2] < 17)
    x0 = a[a[:, 1] < 1, 1].mean()
    x1 = a[a[:, 1] > xmax - 1, 1].mean()
    g = -1.0 / (x1 - x0)
    # on average exact; single discs scatter with the random lattice (measured: median 1.8 %,
    # 95th percentile 7 %, largest 39 % of 693 discs)
    err = np.abs(a[inner, 7] / g - 1)
    assert abs(a[inner, 7].mean() / g - 1) < 0.01
    assert np.median(err) < 0.03 and np.percentile(err, 95) < 0.1
    assert abs(a[inner, 8].mean()) < 0.01 * abs(g)
    area = math.pi * a[:, 3] ** 2
    assert np.allclose(a[:, 4], -a[:, 7] * area, rtol=1e-12, atol=1e-15)
    assert np.allclose(a[:, 5], -a[:, 8] * area, rtol=1e-12, atol=1e-15)


def pressure_force_case(wd, extra, seed=8, hole=True):
    """30 x 30 packing (a wellbore of radius 2 at the centre if hole), fix hfrac/flow with the
    keywords extra, one step; returns the discs' dump rows (id x y fx fy) and the wellbore
    pressure"""
    holes = [("circle", 15.0, 15.0, 2.0)] if hole else []
    net, data = verify.packing(str(wd), 30.0, 30.0, seed, holes=holes)
    text = verify.header(data) + f"""timestep 1.0
region well sphere 15 15 0 4.0 side in
region outer block 0.5 29.5 0.5 29.5 INF INF side out
fix flow all hfrac/flow lambda 1e-2 porosity 0.1 tol 1e-12 pores disc.data.triangles {extra}
dump d all custom 1 d.dump id x y f_flow[4] f_flow[5]
dump_modify d sort id format float %.17g
run 1
"""
    verify.run(str(wd), text)
    return read_dump_atoms(wd / "d.dump")


def test_cell_force_uniform_pressure_pushes_no_disc(tmp):
    # force cell: -(closed integral of p n) over each disc's dual cell; a uniform pressure (p0 1,
    # closed lattice) pushes no disc: every cell is closed (interior: the polygon of its pores'
    # nodes; boundary: closed along the boundary bonds), to round-off
    a = pressure_force_case(tmp / "uniform", "p0 1.0 force cell", hole=False)
    assert np.abs(a[:, 3:5]).max() < 1e-13
    # the same lattice and pressure level with a source: the non-uniform part pushes discs
    b = pressure_force_case(tmp / "source", "p0 1.0 source 15 15 1e-3 force cell", hole=False)
    assert np.abs(b[:, 3:5]).max() > 1e-6


def test_cell_forces_add_up_to_the_boundary_ones(tmp):
    # a wellbore fed at a rate, the outer edges drained (pressure 0): with force cell every
    # throat's dual edge pushes its two discs apart with equal and opposite forces, and the
    # wellbore's uniform pressure on the closed hole wall adds up to nothing, so the pressure
    # forces sum to zero; eq. 10's least-squares gradients (force yes) do not (the held rim
    # carries the rest: measured 22 % of p 2a on a pressurised crack, examples/crack)
    ext = "boundary well rate 1e-3 boundary outer pressure 0.0"
    c = pressure_force_case(tmp / "cell", ext + " force cell")
    y = pressure_force_case(tmp / "yes", ext + " force yes")
    scale = np.abs(c[:, 3:5]).sum()
    assert scale > 0
    assert np.abs(c[:, 3:5].sum(axis=0)).max() < 1e-12 * scale
    assert np.abs(y[:, 3:5].sum(axis=0)).max() > 1e-4 * scale
    # the wall discs are pushed away from the well, both ways
    r = np.hypot(c[:, 1] - 15.0, c[:, 2] - 15.0)
    wall = r < 3.0
    radial = ((c[:, 1] - 15.0) * c[:, 3] + (c[:, 2] - 15.0) * c[:, 4]) / r
    assert np.all(radial[wall] > 0)


def test_restart_continues(tmp):
    net, data = verify.packing(str(tmp), 30.0, 30.0, 4)
    flow = ("fix flow all hfrac/flow lambda 1 porosity 0.1 tol 1e-12 source 15 15 1.0 "
            f"pores {data}.triangles")
    verify.run(str(tmp / "a"), verify.header(data) + f"timestep 0.1\n{flow} dump 10 p\nrun 10\n")
    verify.run(str(tmp / "b"), verify.header(data) + f"timestep 0.1\n{flow}\nrun 5\nwrite_restart r.restart\n")
    restart = f"read_restart r.restart\ncomm_modify vel yes cutoff 4.5\ntimestep 0.1\n{flow} dump 10 p\nrun 5\n"
    verify.run(str(tmp / "b"), restart)
    pa = np.loadtxt(tmp / "a" / "p.10.pores")
    pb = np.loadtxt(tmp / "b" / "p.10.pores")
    assert np.abs(pa[:, 2] - pb[:, 2]).max() < 1e-9 * np.abs(pa[:, 2]).max()


def test_pores_from_bonds_match_file(tmp):
    net, data = verify.packing(str(tmp), 30.0, 30.0, 6)
    common = verify.header(data) + "timestep 0.1\n"
    for name, extra in (("file", f"pores {data}.triangles"), ("bonds", "")):
        verify.run(str(tmp / name), common + f"fix flow all hfrac/flow tol 1e-12 source 15 15 1 {extra} dump 5 p\nrun 5\n")
    a = np.loadtxt(tmp / "file" / "p.5.pores")
    b = np.loadtxt(tmp / "bonds" / "p.5.pores")
    assert len(a) == len(b) == len(net.triangles)
    ka = np.lexsort(a[:, :2].T)
    kb = np.lexsort(b[:, :2].T)
    assert np.allclose(a[ka], b[kb], rtol=1e-8, atol=1e-14)


@pytest.mark.parametrize("line,message", [
    ("fix f all hfrac/flow lambda -1", "lambda must be > 0"),
    ("fix f all hfrac/flow tol 2", "tol must be < 1"),
    ("fix f all hfrac/flow solver lu", "Unknown fix hfrac/flow solver lu"),
    ("fix f all hfrac/flow boundary nowhere pressure 1\nrun 0", "region nowhere does not exist"),
    ("fix f all hfrac/flow boundary r flux 1", "needs pressure or rate"),
    ("fix f all hfrac/flow bogus 1", "Unknown fix hfrac/flow keyword bogus"),
    ("fix f all hfrac/flow pores missing.txt\nrun 0", "Cannot open fix hfrac/flow pores file"),
    ("region far block 100 200 100 200 INF INF\nfix f all hfrac/flow boundary far rate 1\nrun 0",
     "contains no boundary edge"),
    ("fix f all hfrac/flow aperture", "Illegal fix hfrac/flow aperture command: missing argument"),
    ("fix f all hfrac/flow source 1e200 5 1\nrun 0", "source 1e+200 5 lies outside the simulation box"),
    ("fix f all hfrac/flow pores ''", "Fix hfrac/flow pores needs a file name"),
    ("fix f all hfrac/flow p0 1e400", "out of range"),
    ("fix f all hfrac/flow couple 0 5", "couple must be > 0"),
    ("fix f all hfrac/flow couple 1 5", "couple tol must be < 1"),
    ("fix f all hfrac/flow couple 1e-6 0", "couple maxiter must be >= 1"),
    ("fix f all hfrac/flow couple 1e-6", "Illegal fix hfrac/flow couple command: missing argument"),
    ("fix f all hfrac/flow newton maybe", "Expected boolean parameter instead of 'maybe'"),
    ("fix f all hfrac/flow force maybe", "Fix hfrac/flow force must be yes, no or cell, not maybe"),
    ("fix f all hfrac/flow loose free", "Fix hfrac/flow loose must be wall or open, not free"),
    ("fix f all hfrac/flow monolithic maybe",
     "Fix hfrac/flow monolithic must be no, rescue or yes, not maybe"),
    ("fix f all hfrac/flow matrix maybe", "Expected boolean parameter instead of 'maybe'"),
    ("fix f all hfrac/flow matrix no boundary r rate 1\nrun 1", "with matrix no the wellbore"),
    ("fix f all hfrac/flow matrix no boundary r pressure 0\nrun 0", "no node is reachable by fluid"),
    ("fix f all hfrac/flow boundary r rate 1 store -1", "Fix hfrac/flow boundary store must be >= 0"),
    ("fix f all hfrac/flow boundary r rate 1 store", "Illegal fix hfrac/flow boundary store command"),
    ("fix f all hfrac/flow boundary r rate 1 start nan", "Expected floating point parameter instead of 'nan'"),
    ("fix f all hfrac/flow cavitation 1e400", "out of range"),
    ("fix f all hfrac/flow cavitation", "Illegal fix hfrac/flow cavitation command: missing argument"),
    ("fix f all hfrac/flow mirror nogroup y\nrun 0", "Fix hfrac/flow mirror group nogroup does not exist"),
    ("fix f all hfrac/flow mirror all z", "Fix hfrac/flow mirror direction must be x or y, not z"),
    ("fix f all hfrac/flow source 5 5 1\nfix g all hfrac/flow source 5 5 1\nrun 0",
     "Fix hfrac/flow f and g both apply pressure forces; use force no on one"),
])
def test_errors(tmp, line, message):
    net, data = verify.packing(str(tmp), 10.0, 10.0, 1)
    err = lammps_error(verify.header(data) + "region r block INF 1 INF INF INF INF\n" + line + "\n", tmp)
    assert message in err, err


def bad_pores(tmp, edit):
    """The ERROR line of a run whose pores file was changed by edit(list of triangle rows)."""
    net, data = verify.packing(str(tmp), 12.0, 12.0, 2, holes=[("circle", 6.0, 6.0, 2.0)])
    rows = [l for l in open(data + ".triangles") if not l.startswith("#")]
    rows = edit(rows, net)
    with open(data + ".bad", "w") as f:
        f.writelines(rows)
    return lammps_error(verify.header(data) + f"fix f all hfrac/flow source 3 3 1 pores {data}.bad\nrun 0\n", tmp)


def test_pores_file_must_tile_the_bonds(tmp):
    import math
    # a triangle next to the well dropped: its wall bond borders no triangle
    def drop_wall(rows, net):
        c = np.hypot(*(net.xy - 6.0).T)
        for k, r in enumerate(rows):
            ids = [int(v) - 1 for v in r.split()]
            if (c[ids] < 2.8).sum() >= 2:
                return rows[:k] + rows[k + 1:]
        raise AssertionError("no triangle at the well")
    assert "borders no triangle" in bad_pores(tmp / "a", drop_wall)
    # extra columns on a line
    err = bad_pores(tmp / "b", lambda rows, net: [rows[0].rstrip() + " 7\n"] + rows[1:])
    assert "bad line" in err, err
    # a triangle listed twice
    err = bad_pores(tmp / "c", lambda rows, net: rows + [rows[3]])
    assert "is listed twice" in err, err
    # a triangle of discs across the well (no bond among its edges, edges far longer than bonds)
    def across(rows, net):
        c = np.hypot(*(net.xy - 6.0).T)
        ang = np.arctan2(*(net.xy - 6.0).T[::-1])
        wall = np.nonzero(c < 2.8)[0]
        pick = [wall[np.argmin(np.abs(np.angle(np.exp(1j * (ang[wall] - a)))))] for a in
                (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]
        return rows + [" ".join(str(i + 1) for i in pick) + "\n"]
    err = bad_pores(tmp / "d", across)
    assert "longer than 1.5 x the longest bond" in err or "has no bond among its edges" in err, err


def test_isolated_cracks_every_pore_matches_elimination(tmp):
    # cracks joined to nothing at fracture/matrix contrasts up to 1e14: a Krylov solve to
    # relative residual tol leaves their mean pressure off by ~tol x contrast (0.12 of the
    # pressure range at 1e14 before the refinement); the target is 1e-6 of the range (1)
    r = verify.isolated(str(tmp))
    assert len(r["cases"]) == 8 * 3
    for c in r["cases"]:
        assert c["max_diff"] < 1e-6, c


def test_wellbore_pore_with_two_throats_to_the_well(tmp):
    # the second solve sets the matrix again: both throats of the pore must stay in its row
    r = verify.wellbore(str(tmp))
    assert r["pores_with_two_well_throats"] >= 1
    assert r["max_diff"] < 1e-9, r    # tol 1e-12 on a system of condition ~1e2-1e3


def test_requires_beam_bonds(tmp):
    net, data = verify.packing(str(tmp), 10.0, 10.0, 1)
    text = header(data, bond_style="zero", bond_coeff="bond_coeff *") + \
        "fix f all hfrac/flow\nrun 0\n"
    err = lammps_error(text, tmp)
    assert "requires bond_style hfrac/beam" in err, err


def test_a_failed_solve_falls_back_to_a_direct_one(tmp):
    # maxiter 1: PCG fails, with the kept AMG setup and with a new one; the direct solve it
    # falls back to must give the pressures of a converged PCG run (tol 1e-12 on a system of
    # condition ~1e2-1e3: 1e-9 of the largest pressure), and the log must say so
    net, data = verify.packing(str(tmp), 20.0, 20.0, 1)
    p = {}
    for name, extra, np_ in (("pcg", "", 1), ("direct", " maxiter 1", 1), ("direct2", " maxiter 1", 2)):
        verify.run(str(tmp / name), verify.header(data) + "timestep 0.1\n"
                   f"fix f all hfrac/flow source 10 10 1 tol 1e-12{extra} dump 5 p\nrun 5\n", np_=np_)
        log = open(tmp / name / "log.lammps").read()
        p[name] = np.loadtxt(tmp / name / "p.5.pores")[:, 2]
        m = re.search(r"(\d+) solves, \d+ AMG setups, \d+ refinement solves, \d+ solves retried "
                      r"with a new setup, (\d+) solved directly", log)
        assert m, log
        nsolve, ndirect = int(m.group(1)), int(m.group(2))
        if name == "pcg":
            assert ndirect == 0, log
        else:
            assert ndirect == nsolve >= 5
            assert "PCG solve failed at step 1" in log and "solved directly instead" in log
    assert np.abs(p["pcg"] - p["direct"]).max() < 1e-9 * np.abs(p["pcg"]).max()
    # every rank factors the whole matrix: the same pressures on 2 ranks, to rounding
    assert np.abs(p["direct2"] - p["direct"]).max() < 1e-12 * np.abs(p["pcg"]).max()


def test_gmres_matches_pcg(tmp):
    net, data = verify.packing(str(tmp), 20.0, 20.0, 2)
    p = {}
    for solver in ("pcg", "gmres"):
        verify.run(str(tmp / solver), verify.header(data) + "timestep 0.1\n"
                   f"fix f all hfrac/flow source 10 10 1 tol 1e-12 solver {solver} dump 5 p\nrun 5\n")
        p[solver] = np.loadtxt(tmp / solver / "p.5.pores")[:, 2]
    assert np.abs(p["pcg"] - p["gmres"]).max() < 1e-9 * np.abs(p["pcg"]).max()


def test_python_module(tmp, lmps):
    # the same scene driven from Python: per-step volumes from the fix vector, pressures per disc
    net, data = verify.packing(str(tmp), 20.0, 20.0, 3)
    lmp = lmps()
    lmp.commands_string(verify.header(data) + "timestep 0.1\n"
                        f"fix flow all hfrac/flow source 10 10 0.5 tol 1e-12 pores {data}.triangles\n")
    for step in range(1, 4):
        lmp.command("run 1")
        t = lmp.extract_fix("flow", 0, 1, 0)
        injected = lmp.extract_fix("flow", 0, 1, 2)
        stored = lmp.extract_fix("flow", 0, 1, 3)
        assert t == pytest.approx(0.1 * step)
        assert injected == pytest.approx(0.05 * step)
        assert stored == pytest.approx(injected, rel=1e-9)    # closed boundary: all stays
    p = lmp.numpy.extract_fix("flow", 1, 2)    # per-atom pressure, gradient and force applied
    assert p.shape[1] == 5 and np.isfinite(p).all() and p[:, 0].max() > 0
    # the force applied is -grad p pi r^2 on the bonded discs of the group (here all)
    r = lmp.numpy.extract_atom("radius")
    assert np.allclose(p[:, 3:5], -p[:, 1:3] * (np.pi * r ** 2)[:, None], rtol=1e-12, atol=0)


def test_loose_open_throats_conduct_at_the_disc_radius(tmp):
    # a channel across a triangular lattice (row 3 cut) and, away from it, a disc with all its
    # bonds cut: a loose piece of one disc, held by fix hfrac/relax (next to the channel, a
    # triangle of its pores would have no bond among its edges). With loose wall its broken
    # throats conduct at the residual aperture b as every broken throat; with loose open at
    # the disc's radius (0.5), by the cubic law, and only those throats
    nx, ny, b = 20, 8, 0.01
    wd = tmp / "loose"
    net, data, ncut = verify.cracked(str(wd), nx, ny, [(3, -1.0, nx + 1.0)])
    row = np.round(net.xy[:, 1] / (math.sqrt(3) / 2)).astype(int)
    k = int(np.argmin(np.abs(net.xy[:, 0] - 10.0) + 100 * (row != 6)))
    bonds = net.bonds[(net.bonds[:, 0] != k) & (net.bonds[:, 1] != k)]
    assert len(net.bonds) - len(bonds) == 6
    net.bonds = bonds
    verify.write_data(data, net)
    xmax = net.xy[:, 0].max()
    T = {}
    for mode, np_ in (("wall", 1), ("open", 1), ("open2", 2)):
        verify.run(str(wd / mode), verify.header(data) + f"""timestep 1e6
region left block INF 0.4 INF INF INF INF
region right block {xmax - 0.4} INF INF INF INF INF
group held region left
group right region right
group held union held right
group mobile subtract all held
fix flow all hfrac/flow lambda 1 kmatrix 1e-12 porosity 0.1 aperture {b} tol 1e-12 force no matrix no &
    boundary left pressure 1.0 boundary right pressure 0.0 pores {data}.triangles &
    loose {mode[:4]} dump 1 t
fix qs mobile hfrac/relax tol 1e-10
run 1
""", np_=np_)
        th = np.loadtxt(wd / mode / "t.1.throats", comments="#")
        log = open(wd / mode / "log.lammps").read()
        T[mode] = th
        assert re.search(r"1 discs in loose pieces", log), log
    wall, opn = T["wall"], T["open"]
    at = (wall[:, 0] == k + 1) | (wall[:, 1] == k + 1)
    assert at.sum() == 6 and np.all(wall[at, 4] == 1)
    assert np.allclose(wall[:, 5], opn[:, 5])               # apertures: the geometry's in both
    broken = wall[:, 4] == 1
    # wall: every broken throat at b; open: those at the loose disc at 0.5 (matrix no: no matrix
    # conductance beside the cubic law)
    ratio = opn[broken & at, 6] / wall[broken & at, 6]
    assert ratio == pytest.approx(np.full(6, (0.5 / b) ** 3), rel=1e-6)
    assert np.array_equal(opn[~at, 6], wall[~at, 6])
    assert "6 broken throats at discs of loose pieces" in open(wd / "open" / "log.lammps").read()
    assert np.array_equal(T["open2"][:, 6], opn[:, 6])    # the same on 2 ranks


@pytest.mark.parametrize("feed", ["source", "rate"])
def test_fracture_reach_counts_only_the_fed_crack(tmp, lmps, feed):
    # two cracks between rows of a triangular lattice: one fed (from a source at its middle, or
    # from a rate boundary on the left edge that it reaches), one joined to nothing. f_flow[16-21]
    # count the fed crack's broken throats, the bounding box of their bonds' midpoints and their
    # largest distance from the injection point; f_flow[22-26] count the other crack's and give
    # its bounding box
    nx, ny = 20, 10
    h = math.sqrt(3) / 2
    fed = (4, 2.0, 8.0) if feed == "source" else (4, -1.0, 6.0)
    net, data, ncut = verify.cracked(str(tmp), nx, ny, [fed, (7, 12.0, 17.0)])
    full = verify.cracked(str(tmp / "full"), nx, ny, [])[0].bonds
    kept = {tuple(b) for b in net.bonds}
    mid = np.array([0.5 * (net.xy[i] + net.xy[j]) for i, j in full if (i, j) not in kept])
    assert len(mid) == ncut
    ours = mid[np.abs(mid[:, 1] - 4.5 * h) < 0.1]
    other = mid[np.abs(mid[:, 1] - 7.5 * h) < 0.1]
    assert len(ours) > 0 and len(other) > 0 and len(ours) + len(other) == ncut
    if feed == "source":
        x0, y0 = 5.0, 4.5 * h
        flow = f"source {x0} {y0} 0.1"
    else:
        flow = "boundary left rate 0.1"
    lmp = lmps()
    lmp.commands_string(verify.header(data) + "timestep 0.1\n"
                        "region left block INF 0.4 INF INF INF INF\n"
                        f"fix flow all hfrac/flow {flow} pores {data}.triangles dump 1 {tmp}/t\n"
                        "run 1\n")
    got = [lmp.extract_fix("flow", 0, 1, k) for k in range(15, 26)]
    if feed == "rate":
        # the injection point: the mean midpoint of the well's wall throats (to the node after
        # the pores), from the dump
        npores = len(verify.pores(str(tmp / "t.1.pores")))
        th = np.atleast_2d(np.loadtxt(tmp / "t.1.throats", comments="#"))
        wall = th[th[:, 3] == npores]
        assert len(wall) == ny - 1
        x0, y0 = np.mean([0.5 * (net.xy[int(a) - 1] + net.xy[int(b) - 1]) for a, b in wall[:, :2]],
                         axis=0)
    far = np.hypot(ours[:, 0] - x0, ours[:, 1] - y0).max()
    want = [len(ours), ours[:, 0].min(), ours[:, 0].max(), 4.5 * h, 4.5 * h, far,
            len(other), other[:, 0].min(), other[:, 0].max(), 7.5 * h, 7.5 * h]
    assert got == pytest.approx(want, rel=1e-9, abs=1e-9)
