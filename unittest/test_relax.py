"""fix hfrac/relax: relaxation with rotations and the breaking loop (issue 3)."""
import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import TOP, clean_env, commands, header, lammps_error, run_lmp
from hfrac import Network, write_data
from hfrac.packing import pack

UNIAXIAL = os.path.join(TOP, "examples", "uniaxial")


def cantilever(tmp, n=10, d=1.0):
    xy = np.array([[i * d, 0.0] for i in range(n)])
    net = Network(xy, np.full(n, 0.5 * d), np.array([[i, i + 1] for i in range(n - 1)]),
                  (-2, n * d + 2, -5, 5))
    write_data(tmp / "beam.data", net)
    return tmp / "beam.data"


@pytest.mark.parametrize("method,Phi", [("newton", 0.0), ("newton", 2.0), ("fire", 0.0), ("cg", 1.0)])
def test_cantilever_tip_deflection(tmp, lmps, method, Phi):
    """Clamped chain of beams under a tip load: Timoshenko/Euler-Bernoulli tip deflection
    delta = F L^3 / (3 EI) + F L Phi d^2 / (12 EI), EI = k_s d^2 (1 + Phi) / 12. The elements are
    exact for a point load, so only geometric nonlinearity (delta/L)^2 ~ 1e-9 and the relaxation
    tolerance separate the two."""
    n, d, ks, F = 10, 1.0, 0.2, 1e-7
    data = cantilever(tmp, n, d)
    lmp = lmps()
    commands(lmp, header(data, bond_coeff=f"bond_coeff * kn 1.0 0 ratio {ks} Phi {Phi}"))
    tol = 1e-9
    commands(lmp, f"""
group clamp id 1
group tip id {n}
group free subtract all clamp
fix tipload tip addforce 0.0 {F} 0.0
fix qs free hfrac/relax method {method} tol {tol} break no
run 0 post no
""")
    ids = lmp.numpy.extract_atom("id")
    y = lmp.numpy.extract_atom("x")[:, 1]
    delta = y[ids == n][0]
    L = (n - 1) * d
    EI = ks * d * d * (1 + Phi) / 12
    expect = F * L ** 3 / (3 * EI) + F * L * Phi * d * d / (12 * EI)
    # residual force tol * f_ref acting on the softest mode gives a relative error below 1e-4
    assert delta == pytest.approx(expect, rel=1e-4)
    assert lmp.numpy.extract_fix("qs", 0, 1, 3) < tol


def small_sample(tmp, seed=2):
    net = pack(20.0, 40.0, seed=seed)
    write_data(tmp / "sample.data", net)
    return tmp / "sample.data", net


def uniaxial(data, out, extra=""):
    return (f"variable data index {data}\nvariable out index {out}\n"
            f"variable potdir index {os.path.join(TOP, 'potentials')}\n{extra}"
            + open(os.path.join(UNIAXIAL, "in.uniaxial")).read())


@pytest.mark.parametrize("rewind", ["no", "yes"])
def test_break_sequence_independent_of_ranks(tmp, rewind):
    """The same beams break in the same order for 1, 2 and 4 ranks, at the example's default
    tolerance, with and without rewind. Forces are summed in an order that depends on the
    decomposition, so relaxed states agree to roundoff only, and tau to a few ulps times the
    condition of the relaxation."""
    data, _ = small_sample(tmp)
    seqs = {}
    for np_ in (1, 2, 4):
        d = tmp / f"np{np_}"
        d.mkdir()
        run_lmp(uniaxial(data, d, f"variable rewind index {rewind}\n"), d, np_)
        b = np.loadtxt(d / "breaks.txt", ndmin=2)
        seqs[np_] = b
    assert len(seqs[1]) > 20
    for np_ in (2, 4):
        assert len(seqs[np_]) == len(seqs[1])
        np.testing.assert_array_equal(seqs[np_][:, :3], seqs[1][:, :3])
        np.testing.assert_allclose(seqs[np_][:, 3], seqs[1][:, 3], rtol=1e-9)


def test_breaks_are_removed_and_become_contacts(tmp, lmps):
    """After the run the bond count drops by the number of breaks, on every atom too, and a
    broken pair pressed together feels the contact (special list updated)."""
    data, net = small_sample(tmp)
    lmp = lmps()
    lmp.commands_string(uniaxial(data, tmp))
    nb = lmp.extract_global("nbonds")
    broken = lmp.numpy.extract_fix("qs", 0, 0)
    assert broken > 0
    assert nb == len(net.bonds) - broken
    b = np.loadtxt(tmp / "breaks.txt", ndmin=2)
    assert len(b) == broken
    assert (b[:, 3] > 1.0).all()    # every removed beam exceeded eq. 3
    # every atom's bond and 1-2 special lists lost the removed beams: counted by LAMMPS's own
    # compute over the atoms, twice the bonds left (each bond once per end)
    lmp.command("compute nb all nbond/atom")
    lmp.command("compute nbt all reduce sum c_nb")
    lmp.command("thermo_style custom step c_nbt epair")
    lmp.command("thermo_modify norm no")
    lmp.command("run 0 post no")
    from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR
    assert lmp.extract_compute("nbt", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR) == 2 * (len(net.bonds) - broken)
    # a removed beam's two discs now feel the contact: pressed together by delta along their
    # line, the pair energy rises by the contact law's (pair_coeff kc, onset w = 1e-3 d_c)
    for fid in ("csv", "stopeq", "stop", "hist", "qs"):    # else its setup would relax the pair apart
        lmp.command(f"unfix {fid}")
    ids = lmp.numpy.extract_atom("id")
    x = lmp.numpy.extract_atom("x")
    r = lmp.numpy.extract_atom("radius")
    ta, tb = int(b[0, 1]), int(b[0, 2])
    ia, ib = np.flatnonzero(ids == ta)[0], np.flatnonzero(ids == tb)[0]
    e0 = lmp.get_thermo("epair")
    # contact distance: r_a + r_b, or the reference distance where the packing overlaps
    dc = min(r[ia] + r[ib], np.linalg.norm(net.xy[ta - 1] - net.xy[tb - 1]))
    u = (x[ib, :2] - x[ia, :2]) / np.linalg.norm(x[ib, :2] - x[ia, :2])
    delta = 0.02
    x[ib, :2] = x[ia, :2] + (dc - delta) * u
    lmp.command("run 0 post no")
    kc, w = 1.0, 1e-3 * dc
    # (moving the disc changes its other contacts a little: 2e-6 of this here; without the
    # contact, i.e. a stale special list, the change would be 0)
    assert lmp.get_thermo("epair") - e0 == pytest.approx(kc * ((delta - w / 2) ** 2 / 2 + w * w / 24), rel=1e-4)


def test_predictor_same_equilibria_fewer_iterations(tmp):
    """The load-step predictor changes only where a relaxation starts: the stresses of every
    load step agree with those of a run without it to the relaxation tolerance (tol 1e-9 of a
    breaking force; 1e-6 relative leaves room for the condition of the lattice), and from the
    third step on (two steps give the first increment) one Newton iteration per step is
    enough, against two without it."""
    data, _ = small_sample(tmp)
    res = {}
    for flag in ("yes", "no"):
        d = tmp / flag
        d.mkdir()
        text = uniaxial(data, d, "variable steps index 12\nvariable break index no\n"
                        "variable tol index 1e-9\n")
        text = text.replace("hfrac/relax tol ${tol}", f"hfrac/relax predict {flag} tol ${{tol}}")
        run_lmp(text, d, 1)
        res[flag] = np.loadtxt(d / "stress_strain.csv", delimiter=",", skiprows=1, ndmin=2)
    yes, no = res["yes"], res["no"]
    assert len(yes) == len(no) == 13
    np.testing.assert_allclose(yes[1:, 3], no[1:, 3], rtol=1e-6)
    assert (yes[3:, 6] == 1).all(), yes[:, 6]
    assert (no[3:, 6] >= 2).all(), no[:, 6]


def test_rewind_peak_independent_of_load_step(tmp):
    """With rewind, every break happens at the load at which its beam reaches tau = 1, so the
    peak of the tension test no longer depends on the load step: the same peak (to 1e-4,
    room for tau's tolerance of 10 tol and the curvature of the path over a step) and the same
    beams at the peak for load steps 2e-5 and 1e-4, a 5x coarser grid that without rewind puts
    the peak anywhere within a step (8 % of the strain at the peak)."""
    data, _ = small_sample(tmp)
    peaks = {}
    for de in ("2e-5", "1e-4"):
        d = tmp / f"de{de}"
        d.mkdir()
        run_lmp(uniaxial(data, d, f"variable de index {de}\nvariable rewind index yes\n"), d, 1)
        s = np.loadtxt(d / "stress_strain.csv", delimiter=",", skiprows=1, ndmin=2)
        ip = int(np.argmax(s[:, 3]))
        assert 0.0 < s[ip, 8] < 1.0             # the peak step was cut back ...
        assert s[ip + 1, 8] == 0.0 and s[ip + 1, 5] > 0    # ... and its beams break next
        assert (s[1:, 5][s[1:, 8] > 0.0] == 0).all()    # beams break only at a kept load
        peaks[de] = (s[ip, 3], s[ip, 4])
    assert peaks["1e-4"][0] == pytest.approx(peaks["2e-5"][0], rel=1e-4)
    assert peaks["1e-4"][1] == peaks["2e-5"][1]


@pytest.fixture(scope="module")
def tension(tmp_path_factory):
    """The tension example with the parameter set calibrated to E = 1.6 (see its header)."""
    out = tmp_path_factory.mktemp("tension")
    p = subprocess.run([sys.executable, os.path.join(UNIAXIAL, "run.py"), "--out", str(out),
                        "--no-plots", "--pot", "huang2013_E1.6"], capture_output=True, text=True,
                       timeout=900, env=clean_env())
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return out, json.load(open(out / "uniaxial.json"))


def test_tension_example_modulus_and_poisson_ratio(tension):
    """E and nu of the tension example within 10 % of the paper's 1.6 and 0.25."""
    _, res = tension
    assert res["E"] == pytest.approx(1.6, rel=0.10)
    assert res["nu"] == pytest.approx(0.25, rel=0.10)


def test_tension_example_fails_by_a_transverse_crack(tension):
    out, res = tension
    assert res["post_peak_drop"] > 0.5
    b = np.loadtxt(out / "breaks.txt", ndmin=2)
    last = b[b[:, 0] == b[-1, 0]]    # the avalanche of the failing load step
    x, y = last[:, 4], last[:, 5]
    assert x.max() - x.min() > 0.8 * 50.0        # spans the sample's width
    slope = np.polyfit(x, y, 1)[0]
    assert abs(slope) < math.tan(math.radians(30))    # roughly perpendicular to the load


def test_a_stale_matrix_is_assembled_anew_before_damping(tmp_path):
    """Compression with tethered loose pieces, packing and beam seed 5 (examples/uniaxial, about
    80 s): in load step 45, after a break, two Newton steps of the matrix of an earlier state cut
    the residual 18-fold each (so it was not assembled again), and the third step of that matrix
    (length 11, cut to 0.2 bond lengths) and every damped step of it raised the residual: the
    relaxation stopped at 3.6e-5 > tol 1e-6 and the run ended there. With the matrix assembled
    at the state after such a step (doc: fix hfrac/relax, Newton), one step takes it to 7.6e-8,
    and every relaxation of the 46 load steps reaches tol (the run stops at the first one that
    does not: unconverged continue)."""
    out = tmp_path / "c5"
    p = subprocess.run([sys.executable, os.path.join(UNIAXIAL, "run.py"), "--mode", "compression",
                        "--seed", "5", "--packing-seed", "5", "--hold", "tether 0.001",
                        "--loose", "1.0", "--steps", "46", "--no-plots", "--out", str(out)],
                       capture_output=True, text=True, timeout=900, env=clean_env())
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    s = np.loadtxt(out / "stress_strain.csv", delimiter=",", skiprows=1, ndmin=2)
    assert s[-1, 0] == 46                  # not ended by a relaxation above tol
    assert (s[:, 7] <= 1e-6).all()         # every step's last relaxation at tol
    assert s[:, 4].max() > 1000            # past the avalanche of the peak, into the crushing
    log = open(out / "log.lammps").read()
    assert "0 relaxations stopped above tol" in log


def test_an_indefinite_factor_gives_a_descent_step_before_any_damping(tmp_path):
    """Compression with tethered loose pieces, packing and beam seed 2, to the 50 % load drop
    (examples/uniaxial, about 50 s): past the peak the tangent turns indefinite, and a Newton
    step of its factor (negative pivots) that finds no decrease is followed by the step of the
    factor with those pivots made positive, a descent direction of the potential (doc: fix
    hfrac/relax, Newton), before any damped step. Measured: 21 such steps, 4 damped steps left
    of the 62 before, every relaxation at tol, 854 beams as before."""
    out = tmp_path / "c2"
    p = subprocess.run([sys.executable, os.path.join(UNIAXIAL, "run.py"), "--mode", "compression",
                        "--seed", "2", "--packing-seed", "2", "--hold", "tether 0.001",
                        "--loose", "1.0", "--no-plots", "--out", str(out)],
                       capture_output=True, text=True, timeout=900, env=clean_env())
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    r = json.load(open(out / "uniaxial.json"))
    assert r["load_drop_at_end"] >= 0.5 and r["unconverged_relaxations"] == 0
    log = open(out / "log.lammps").read()
    m = re.findall(r"(\d+) steps of the factor with its negative pivots made positive, "
                   r"(\d+) damped Newton steps", log)
    assert m, "no count of the steps with the negative pivots made positive"
    flipped, damped = map(int, m[-1])
    assert flipped >= 5 and damped < flipped, (flipped, damped)
    assert "0 relaxations stopped above tol" in log


def test_halt_ends_an_avalanche_at_the_first_state_past_the_drop(tmp):
    """in.uniaxial with midstop yes (fix hfrac/relax halt on the top band's load): tension of a
    small sample fails in one load step's avalanche, and the run ends within it, at the first
    relaxed state whose load has fallen by drop below its largest value at a step's end. Its
    beams are the first ones of the whole avalanche (midstop no), in the same order; and one
    removal fewer (maxbreak, the same sequence cut one beam earlier) has not passed the drop."""
    data, _ = small_sample(tmp)
    drop = 0.5
    runs = {}
    for name, extra in (("whole", "variable midstop index no\n"),
                        ("halted", "variable midstop index yes\n")):
        d = tmp / name
        d.mkdir()
        run_lmp(uniaxial(data, d, extra + f"variable drop index {drop}\n"), d, 1)
        runs[name] = (np.loadtxt(d / "stress_strain.csv", delimiter=",", skiprows=1, ndmin=2),
                      np.loadtxt(d / "breaks.txt", ndmin=2))
    (sw, bw), (sh, bh) = runs["whole"], runs["halted"]
    assert sh.shape[1] == 11 and sh[-1, 0] == sw[-1, 0]    # the same failing step, the last
    fail = int(sh[-1, 0])
    n_in_step = int(sh[-1, 5])
    assert 0 < n_in_step < int(sw[-1, 5])                 # cut within the avalanche
    assert len(bh) < len(bw)
    assert np.array_equal(bh[:, 1:3], bw[:len(bh), 1:3])  # the same beams, the same order
    peak_load = sh[:-1, 10].max()                         # largest load at a step's end
    assert sh[-1, 10] <= (1 - drop) * peak_load
    assert sh[-1, 7] <= 1e-6                              # an equilibrium
    assert np.array_equal(sh[:-1], sw[:-1])               # the steps before: as without halt
    assert sh[:-1, 5].max() < n_in_step - 1               # maxbreak below cuts the last step only
    d = tmp / "one_fewer"
    d.mkdir()
    run_lmp(uniaxial(data, d, f"variable midstop index no\nvariable drop index {drop}\n"
                     f"variable steps index {fail}\nvariable maxbreak index {n_in_step - 1}\n"),
            d, 1)
    s1 = np.loadtxt(d / "stress_strain.csv", delimiter=",", skiprows=1, ndmin=2)
    row = s1[s1[:, 0] == fail][0]
    assert row[5] == n_in_step - 1
    assert row[10] > (1 - drop) * peak_load


BAD_FIX = [
    ("fix qs all hfrac/relax tol -1", "Fix hfrac/relax tol must lie in [1e-12, 1), not -1"),
    ("fix qs all hfrac/relax method newt", "Unknown fix hfrac/relax method newt"),
    ("fix qs all hfrac/relax foo 1", "Unknown fix hfrac/relax keyword foo"),
    ("fix qs all hfrac/relax tol", "Illegal fix hfrac/relax tol command: missing argument"),
    ("fix qs all hfrac/relax maxiter 0", "Fix hfrac/relax maxiter must be >= 1"),
    ("fix qs all hfrac/relax break maybe", "Expected boolean parameter instead of 'maybe'"),
    ("fix qs all hfrac/relax predict maybe", "Expected boolean parameter instead of 'maybe'"),
    ("fix qs all hfrac/relax rewind 2", "Expected boolean parameter instead of '2'"),
    ("fix qs all hfrac/relax tol 1e-300", "Fix hfrac/relax tol must lie in [1e-12, 1), not 1e-300"),
    ("fix qs all hfrac/relax unconverged maybe", "Unknown fix hfrac/relax unconverged value maybe"),
    ("fix qs all hfrac/relax loose loose", "Unknown fix hfrac/relax loose value loose: use hold, free or tether"),
    ("fix qs all hfrac/relax loose tether 0", "Fix hfrac/relax loose tether must lie in (0, 1], not 0"),
    ("fix qs all hfrac/relax loose tether", "Illegal fix hfrac/relax loose tether command: missing argument"),
    ("fix qs all hfrac/relax\nfix qs2 all hfrac/relax",
     "Only one fix hfrac/relax may be defined; fix qs2 is another"),
    ("group g id 1\nset group g diameter 0.0\nfix qs all hfrac/relax",
     "Bond style hfrac/beam: atom 1 has radius 0; radii must be > 0 and finite"),
    ("fix qs all hfrac/relax halt drop", "Fix hfrac/relax halt needs a variable v_name, not drop"),
    ("fix qs all hfrac/relax halt v_nope", "Fix hfrac/relax halt variable nope does not exist"),
    ("variable s string abc\nfix qs all hfrac/relax halt v_s",
     "Fix hfrac/relax halt variable s is not equal-style"),
]


@pytest.mark.parametrize("line,message", BAD_FIX)
def test_bad_fix_input(tmp, line, message):
    data = cantilever(tmp, 3)
    err = lammps_error(header(data) + line + "\nrun 0\n", tmp)
    assert message in err, err


def cut_chain(tmp, lmps, n, F, relax=""):
    """A chain of n discs clamped at disc 1 whose bond 4-5 is missing (discs 5..n are a piece
    with no held disc), every other disc loaded by F in y, relaxed with these fix hfrac/relax
    options; returns the instance."""
    xy = np.array([[float(i), 0.0] for i in range(n)])
    bonds = np.array([[i, i + 1] for i in range(n - 1) if i != 3])
    write_data(tmp / "cut.data", Network(xy, np.full(n, 0.5), bonds, (-2, n + 2, -5, 5)))
    lmp = lmps()
    commands(lmp, header(tmp / "cut.data", bond_coeff="bond_coeff * kn 1.0 0 ratio 0.2"))
    commands(lmp, f"""
group clamp id 1
group free subtract all clamp
fix load free addforce 0.0 {F} 0.0
fix qs free hfrac/relax tol 1e-10 break no {relax}
run 0 post no
""")
    return lmp


def test_loose_piece_is_held_and_counted(tmp, lmps):
    """The cut chain: under a load on every disc the loose piece has no equilibrium (it would
    drift away); the rule holds it where it is, so the relaxation converges on the rest and the
    piece does not move."""
    n = 10
    lmp = cut_chain(tmp, lmps, n, 1e-6)
    ids = lmp.numpy.extract_atom("id")
    y = lmp.numpy.extract_atom("x")[:, 1]
    assert lmp.numpy.extract_fix("qs", 0, 1, 8) == n - 4    # [9]: discs 5..10 loose
    assert lmp.numpy.extract_fix("qs", 0, 1, 3) < 1e-10     # the rest is in equilibrium
    assert np.all(y[ids >= 5] == 0.0)                        # the loose piece was not moved
    assert np.all(y[(ids > 1) & (ids <= 4)] > 0.0)           # the bonded part bent under the load


def test_loose_piece_tethered(tmp, lmps):
    """The cut chain with loose tether K: the loose piece (a straight rigid chain of 6 discs)
    moves under its uniform load as a body on its tethers, K k_n per disc: by F / (K k_n) (k_n =
    1, no spread), with no rotation; the rest as with hold."""
    n, K, F = 10, 0.01, 1e-6
    lmp = cut_chain(tmp, lmps, n, F, f"loose tether {K}")
    ids = lmp.numpy.extract_atom("id")
    y = lmp.numpy.extract_atom("x")[:, 1]
    assert lmp.numpy.extract_fix("qs", 0, 1, 8) == n - 4    # still counted as loose
    assert lmp.numpy.extract_fix("qs", 0, 1, 3) < 1e-10     # and in equilibrium, the piece too
    assert y[ids >= 5] == pytest.approx(np.full(n - 4, F / K), rel=1e-6)
    assert np.all(y[(ids > 1) & (ids <= 4)] > 0.0)


def pushed_chain(tmp, lmps, n, F, relax=""):
    """A chain of n touching discs along x (radius 0.5, spacing 1) clamped at disc 1, its bond 4-5
    missing (discs 5..n loose), disc 4 pushed by F in +x into disc 5; returns disc 4's x after
    the relaxation, and the instance."""
    xy = np.array([[float(i), 0.0] for i in range(n)])
    bonds = np.array([[i, i + 1] for i in range(min(n, 4) - 1)] +
                     [[i, i + 1] for i in range(4, n - 1)])
    write_data(tmp / f"push{n}.data", Network(xy, np.full(n, 0.5), bonds.reshape(-1, 2),
                                             (-2, n + 2, -5, 5)))
    lmp = lmps()
    commands(lmp, header(tmp / f"push{n}.data", bond_coeff="bond_coeff * kn 1.0 0 ratio 0.2"))
    commands(lmp, f"""
group clamp id 1
group free subtract all clamp
group tip id 4
fix load tip addforce {F} 0.0 0.0
fix qs free hfrac/relax tol 1e-12 break no {relax}
run 0 post no
""")
    ids = lmp.numpy.extract_atom("id")
    return lmp.numpy.extract_atom("x")[ids == 4, 0][0], lmp


def test_loose_piece_free_has_no_contacts(tmp, lmps):
    """loose free: the loose piece is held where it came loose, as with hold, but without
    contacts. Disc 4 pushed into the loose piece then moves as if the piece were not there (the
    bonded chain alone), where a held piece pushes back through the contact; the piece itself
    stays where it is and is counted."""
    F = 1e-3
    x_free, lmp = pushed_chain(tmp, lmps, 10, F, "loose free")
    assert lmp.numpy.extract_fix("qs", 0, 1, 8) == 6             # discs 5..10 loose
    ids = lmp.numpy.extract_atom("id")
    x = lmp.numpy.extract_atom("x")[np.argsort(ids), 0]
    assert np.all(x[4:] == np.arange(4.0, 10.0))                  # and not moved
    x_alone, _ = pushed_chain(tmp, lmps, 4, F)
    x_hold, _ = pushed_chain(tmp, lmps, 10, F, "loose hold")
    assert x_alone - 3.0 > 1e-4                                  # the chain stretched
    assert x_free == pytest.approx(x_alone, abs=1e-9 * x_alone)
    assert x_hold - 3.0 < 0.5 * (x_alone - 3.0)                  # the held piece pushes back


def test_unconverged_relaxation_stops_or_breaks_nothing(tmp):
    # maxiter 1 cannot reach tol on a loaded cantilever: by default the run stops with the
    # cause; with unconverged continue it warns and removes no beam from that state
    data = cantilever(tmp, 6)
    text = header(data, bond_coeff="bond_coeff * kn 1.0 0 ratio 0.2 epsc 1e-9 0 phic 1e-9 0") + """
group clamp id 1
group free subtract all clamp
fix load free addforce 0.0 1e-3 0.0
fix qs free hfrac/relax tol 1e-10 maxiter 1 {extra}
run 0 post no
"""
    err = lammps_error(text.format(extra=""), tmp)
    assert "stopped at residual" in err and "maxiter 1 reached" in err, err
    assert "no beam is removed from a state out of equilibrium" in err, err
    assert "rotated by" not in err, err
    p = run_lmp(text.format(extra="unconverged continue") + 'print "broken $(f_qs)"\n', tmp)
    assert "no beam removed from it" in p.stdout
    assert "broken 0" in p.stdout    # every beam is far past eq. 3, none was removed


def test_unconverged_relaxation_names_a_beam_end_turned_past_a_radian(tmp):
    # a disc turned by 170 degrees after the reference state: its beam's rotation (taken in
    # (-pi, pi]) is far past eq. 3's and near the jump of the beam's energy at pi; a relaxation
    # that stops there says so, with the rotation (2.967 rad at the start), and not where none is past a
    # radian (the cantilever above). It stops where its one iteration left the disc.
    data = cantilever(tmp, 6)
    text = header(data, bond_coeff="bond_coeff * kn 1.0 0 ratio 0.2 epsc 1e-9 0 phic 1e-9 0") + """
group clamp id 1
group free subtract all clamp
run 0 post no
set atom 6 quat 0 0 1 170
fix qs free hfrac/relax tol 1e-10 maxiter 1
run 0 post no
"""
    err = lammps_error(text, tmp)
    assert "stopped at residual" in err and "maxiter 1 reached" in err, err
    m = re.search(r"a beam end rotated by ([0-9.]+) rad against its chord", err)
    assert m, err
    # where it stopped: the one Newton step turns a disc by at most 0.1 rad (the step limit)
    assert float(m.group(1)) == pytest.approx(170.0 * math.pi / 180.0, abs=0.11)


def test_non_finite_force_stops(tmp):
    data = cantilever(tmp, 4)
    err = lammps_error(header(data) + """
variable big equal 1e308*10
group clamp id 1
group free subtract all clamp
fix load free addforce v_big 0.0 0.0
fix qs free hfrac/relax
run 0
""", tmp)
    assert "force or torque on atom" in err and "is not finite" in err, err


def pulled_pair(tmp, F, box):
    """Two bonded discs, the first held, the second pulled along x by F (k_n = 1)."""
    net = Network(np.array([[0.0, 0.0], [1.0, 0.0]]), np.full(2, 0.5), np.array([[0, 1]]), box)
    write_data(tmp / "pair.data", net)
    return header(tmp / "pair.data", bond_coeff="bond_coeff * kn 1.0 0 ratio 0.2") + f"""
group held id 1
group free id 2
fix pull free addforce {F} 0.0 0.0
fix qs free hfrac/relax maxiter 400
run 0 post no
"""


def test_a_disc_pushed_out_of_the_box_stops_with_a_message(tmp):
    # the equilibrium lies at x = 1 + F / k_n = 4, beyond the box's side at 3: LAMMPS would lose
    # the disc and stop with "Bond atoms missing"
    err = lammps_error(pulled_pair(tmp, 3.0, (-2, 3, -2, 2)), tmp)
    assert "Fix hfrac/relax: atom 2 left the box" in err, err
    # within the box (the equilibrium at 1.5) the run goes through
    run_lmp(pulled_pair(tmp, 0.5, (-2, 3, -2, 2)), tmp)


def test_fix_needs_beam_bond_style(tmp):
    data = cantilever(tmp, 3)
    text = header(data).replace("bond_style hfrac/beam", "bond_style harmonic").replace(
        "bond_coeff * kn", "bond_coeff * 1.0 1.0 #")
    err = lammps_error(text + "fix qs all hfrac/relax\nrun 0\n", tmp)
    assert "Fix hfrac/relax requires bond_style hfrac/beam" in err, err


def confined(tmp, sxx, syy, seed=5, size=30.0, extra="", relax="break no symmetry roller y",
             error=False, outputs=""):
    """A packing confined by fix hfrac/confine and relaxed, held at the disc nearest its centre
    and, in y, at the disc nearest a point 8 to its right (a roller: together they remove the
    rigid-body modes); returns the printed RESULT values (error: the ERROR line instead)."""
    from hfrac.packing import write_triangles
    net = pack(size, size, seed=seed)
    write_data(tmp / "c.data", net)
    write_triangles(str(tmp / "c.data") + ".triangles", net)
    c, lo, hi = 0.5 * size, 0.25 * size, 0.75 * size
    text = header(tmp / "c.data") + f"""
variable d atom sqrt((x-{c})^2+(y-{c})^2)
compute dmin all reduce min v_d
run 0
variable near atom v_d<=$(c_dmin)+1e-9
group centre variable near
group mobile subtract all centre
variable d2 atom sqrt((x-{c + 8})^2+(y-{c})^2)
compute dmin2 all reduce min v_d2
run 0
variable near2 atom v_d2<=$(c_dmin2)+1e-9
group roller variable near2
region everywhere block INF INF INF INF INF INF
fix conf all hfrac/confine sxx {sxx} syy {syy} pores {tmp / 'c.data'}.triangles region everywhere {extra}
fix qs mobile hfrac/relax tol 1e-10 {relax}
compute s all stress/atom NULL virial
compute sx all reduce sum c_s[1]
compute sy all reduce sum c_s[2]
variable inner atom (x>{lo})&&(x<{hi})&&(y>{lo})&&(y<{hi})
variable sxin atom c_s[1]*v_inner
variable syin atom c_s[2]*v_inner
compute sxi all reduce sum v_sxin
compute syi all reduce sum v_syin
run 0
print "RESULT $(c_sx/f_conf[3]) $(c_sy/f_conf[3]) $(c_sxi/{(hi - lo) ** 2}) $(c_syi/{(hi - lo) ** 2}) $(f_conf[4]) $(f_conf[5]) $(f_qs[4]){outputs}"
"""
    if error:
        return lammps_error(text, tmp)
    p = run_lmp(text, tmp)
    line = [l for l in p.stdout.splitlines() if l.startswith("RESULT")][-1]
    return [float(v) for v in line.split()[1:]]


def test_confinement_the_sample_cannot_hold(tmp):
    # sxx = syy = 5e-3 exceeds what the boundary discs of packing 5 carry: beams there break
    # and boundary discs come loose, held where they came loose, their tractions carried by
    # that hold instead of the rock: a clear error, not a run that reports a stress
    err = confined(tmp, 5e-3, 5e-3, relax="symmetry roller y maxiter 200", error=True)
    assert "Fix hfrac/confine: 2 loaded boundary discs" in err and "cannot hold the confinement" in err, err
    # the same sample holds 3e-3 while breaking is on (one beam breaks)
    sx, sy, *_ = confined(tmp, 3e-3, 3e-3, relax="symmetry roller y maxiter 200")
    assert sx == pytest.approx(-3e-3, rel=0.01) and sy == pytest.approx(-3e-3, rel=0.01)


def test_surround_keeps_what_the_tractions_alone_cannot(tmp):
    # the same overload with surround K: the boundary discs that come loose from the held
    # network stay on the springs of the surround, which take part of their load; the sample
    # reaches equilibrium. The intact sample's stress is the prescribed one with or without the
    # surround: its springs are tied where the confined sample is, and carry nothing there
    K = 0.02
    *_, resid = confined(tmp, 5e-3, 5e-3, relax="symmetry roller y maxiter 200",
                         extra=f"surround {K}")
    assert resid < 1e-10
    sx, sy, _, _, _, _, resid, rx, ry, share = confined(
        tmp, 1e-3, 2e-3, extra=f"surround {K}", outputs=" $(f_conf[6]) $(f_conf[7]) $(f_conf[8])")
    assert resid < 1e-10 and rx == 0.0 and ry == 0.0 and share == 0.0
    assert sx == pytest.approx(-1e-3, rel=0.01) and sy == pytest.approx(-2e-3, rel=0.01)


def test_surround_carries_a_net_load(tmp):
    """Confined with one disc held, then with none: the sample rests on the surround's springs
    alone (K times half of each disc's loaded edges, on x and y), tied where the first
    relaxation left it, which hold it against a net load: in equilibrium their net reaction is
    minus the applied force, exactly; the sample moves as a near-rigid body by about F / (K L),
    L the loaded length. Without a held disc in the first relaxation the sample is one loose
    piece before the springs are tied: a clear error."""
    from hfrac.packing import write_triangles
    net = pack(20.0, 20.0, seed=5)
    write_data(tmp / "c.data", net)
    write_triangles(str(tmp / "c.data") + ".triangles", net)
    # K soft against the lattice: the sample's own deformation under the load (which moves its
    # interior against its boundary by about the load per area times the size squared over E,
    # 1e-4 here) is then a few per cent of its rigid displacement
    K, f = 0.002, 1e-6
    conf = f"""
region everywhere block INF INF INF INF INF INF
fix conf all hfrac/confine sxx 1e-3 syy 1e-3 surround {K} pores {tmp / 'c.data'}.triangles region everywhere
"""
    err = lammps_error(header(tmp / "c.data") + conf + "run 0\n", tmp)
    assert "Fix hfrac/confine surround needs fix hfrac/relax" in err, err
    err = lammps_error(header(tmp / "c.data") + conf + "fix qs all hfrac/relax\nrun 0\n", tmp)
    assert "before the surround's springs are tied: hold at least one disc" in err, err
    text = header(tmp / "c.data") + conf + f"""group one id 100
group rest subtract all one
fix qs rest hfrac/relax tol 1e-10 break no
compute y0 all reduce ave y
variable y0 equal c_y0
run 0 post no
variable ystart equal ${{y0}}
unfix qs
fix load all addforce 0.0 {f} 0.0
fix qs all hfrac/relax tol 1e-10 break no
run 1 post no
print "RESULT $(f_conf[6]) $(f_conf[7]) $(f_conf[2]) $(c_y0-v_ystart) $(f_qs[4]) $(count(all)) $(f_qs[9])"
"""
    p = run_lmp(text, tmp)
    line = [l for l in p.stdout.splitlines() if l.startswith("RESULT")][-1]
    rx, ry, L, dy, resid, n, loose = [float(v) for v in line.split()[1:]]
    F = n * f
    assert resid < 1e-10 and loose == 0
    assert rx == pytest.approx(0.0, abs=1e-8 * F) and ry == pytest.approx(-F, rel=1e-6)
    assert dy == pytest.approx(F / (K * L), rel=0.03)


@pytest.mark.parametrize("seed", [5, 6])
def test_confinement_gives_the_prescribed_stress(tmp, seed):
    # compression positive in, LAMMPS's tension-positive stress out. The sample average is the
    # prescribed stress to the strain (~2e-3: the tractions are dead loads on the reference
    # geometry); a 15 x 15 window of a random lattice scatters by a few percent (measured
    # 0.7-2.6 % on seeds 5 and 6: discs counted by their centres)
    sx, sy, sxi, syi, fx, fy, resid = confined(tmp, 1e-3, 2e-3, seed=seed)
    assert resid < 1e-10
    assert abs(fx) < 1e-15 and abs(fy) < 1e-15    # a closed boundary: no net force
    assert sx == pytest.approx(-1e-3, rel=0.01) and sy == pytest.approx(-2e-3, rel=0.01)
    assert sxi == pytest.approx(-1e-3, rel=0.05) and syi == pytest.approx(-2e-3, rel=0.05)


def test_confine_and_symmetry_bad_input(tmp):
    data = cantilever(tmp, 3)
    for line, message in [
        ("fix c all hfrac/confine pores x region r", "needs at least one of sxx, syy, sxy"),
        ("fix c all hfrac/confine sxx 1 region r", "needs a pores file"),
        ("fix c all hfrac/confine sxx 1 pores x", "needs a region"),
        ("fix c all hfrac/confine sxx 1 pores x region nowhere\nrun 0", "region nowhere does not exist"),
        ("fix c all hfrac/confine sxx 1e400 pores x region r", "out of range"),
        ("fix c all hfrac/confine syy", "Illegal fix hfrac/confine syy command: missing argument"),
        ("fix c all hfrac/confine sxx 1 pores x region r bogus 2", "Unknown fix hfrac/confine keyword bogus"),
        ("fix c all hfrac/confine sxx 1 pores x region r surround -1", "surround must lie in [0, 1], not -1"),
        ("fix c all hfrac/confine sxx 1 pores x region r surround 2", "surround must lie in [0, 1], not 2"),
        ("fix qs all hfrac/relax symmetry nogroup y", "symmetry group nogroup does not exist"),
        ("fix qs all hfrac/relax symmetry all z", "symmetry direction must be x or y, not z"),
        ("fix qs all hfrac/relax method fire symmetry all y", "symmetry requires method newton"),
        ("fix qs all hfrac/relax symmetry all", "Illegal fix hfrac/relax symmetry command: missing argument"),
    ]:
        err = lammps_error(header(data) + "region r block INF INF INF INF INF INF\n" + line + "\nrun 0\n", tmp)
        assert message in err, (line, err)


def mirror_case(tmp, half):
    """A regular lattice of 8 x 9 discs with uniform beams, held on its left column, loaded on
    its right column by fx = F and fy = G (y - y_axis) / y_max: symmetric about row 4. The half
    model keeps rows 4..8, its axis beams (both ends on row 4) at half stiffness and its axis
    discs at half load, and holds the axis discs' y and rotation (symmetry ... y)."""
    from conftest import mirror_lattice
    nx, ny, m = 8, 9, 4
    net, btypes = mirror_lattice(nx, ny, m, half)
    h = math.sqrt(3) / 2
    net.box = (-2.0, nx + 2.0, -2.0, ny * h + 2.0)
    write_data(tmp / "m.data", net, bond_types=btypes)
    coeff = "bond_coeff 1 kn 1.0 0 ratio 0.2 Phi 0.5"
    if half:
        coeff += "\nbond_coeff 2 kn 0.5 0 ratio 0.2 Phi 0.5"
    text = header(tmp / "m.data", bond_coeff=coeff)
    ya = m * h
    half_axis = f"*(1-0.5*(abs(y-{ya})<0.01))" if half else ""
    text += f"""
region left block INF 0.25 INF INF INF INF
region right block {nx - 0.75} INF INF INF INF INF
region axis block INF INF {ya - 0.01} {ya + 0.01} INF INF
group held region left
group right region right
group mobile subtract all held
group axis region axis
group axisfree intersect axis mobile
variable fx atom 1e-4{half_axis}
variable fy atom 1e-4*(y-{ya})/{ya}
fix load right addforce v_fx v_fy 0.0
fix qs mobile hfrac/relax tol 1e-12 break no {'symmetry axisfree y' if half else ''}
compute q all property/atom quatw quatk
dump d all custom 1 m.dump id x y c_q[1] c_q[2]
dump_modify d sort id format float %.17g
run 0
"""
    return text


def test_mirror_symmetry_matches_the_full_domain(tmp):
    full = tmp / "full"
    half = tmp / "half"
    full.mkdir()
    half.mkdir()
    run_lmp(mirror_case(full, False), full)
    run_lmp(mirror_case(half, True), half)
    from conftest import read_dump_atoms
    a = read_dump_atoms(full / "m.dump")
    b = read_dump_atoms(half / "m.dump")
    h = math.sqrt(3) / 2
    top = a[a[:, 2] > 4 * h - 0.01]    # rows 4..8 of the full model, in id order as in the half
    assert len(top) == len(b)
    # the half model's discs at the full model's positions and rotations, to far below the
    # displacements (up to 3.7e-4 here; without the keyword the half model is off by 2.8e-3)
    from hfrac import triangular_lattice
    lattice = triangular_lattice(8, 9, periodic=(False, False)).xy
    assert np.abs(a[:, 1:3] - lattice).max() > 1e-4    # the load did move the discs
    assert np.abs(b[:, 1:3] - top[:, 1:3]).max() < 1e-9
    assert np.abs(b[:, 3:5] - top[:, 3:5]).max() < 1e-9
