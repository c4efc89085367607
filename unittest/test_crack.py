"""A pressurised straight crack against Sneddon, and the lattice's toughness from pre-cut cracks
(examples/crack/crack.py, issue 11)."""
import os
import re
import sys

import pytest

from conftest import TOP, refused

sys.path.insert(0, os.path.join(TOP, "examples", "crack"))
import crack  # noqa: E402


def crack_cli(args, timeout):
    """examples/crack/crack.py with args, in a process of its own (--pot sets the module's
    beams: not in the one the other tests import)"""
    import subprocess
    from hfrac.run import clean_env
    return subprocess.run([sys.executable, os.path.join(TOP, "examples", "crack", "crack.py")]
                          + args, capture_output=True, text=True, timeout=timeout, env=clean_env())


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


def test_toughness_first_break_where_the_linear_response_says(tmp):
    # case toughness finds the pressure of the first break from one probe below it, every
    # beam's eq. 3 being quadratic in a load that the network carries linearly. Check it: 3 %
    # less volume than the predicted critical one breaks nothing, 3 % more breaks that beam
    # first (a = 4 in 80 x 80, the path's beams only)
    r = crack.toughness([4.0], [1], str(tmp / "probe"), guided=True)
    c = r["cases"][0]
    assert c["p_c"] > c["p_probe"]
    # the tip's stress intensity at the first break is the lattice's: of the order of
    # E eps_c sqrt(bond length) (REFERENCE.md; measured 4.0-5.9e-3 over seeds and lengths)
    assert 2e-3 < c["K_Ic"] < 1e-2
    wd = tmp / "probe" / "a4.0_s1"
    data = str(wd / "crack.data")
    v_c = crack.probe_volume(4.0) * c["p_c"] / c["p_probe"]
    for f, broken in ((0.97, False), (1.03, True)):
        out = tmp / f"v{f}"
        out.mkdir()
        _, rows = crack.inject(str(out), data, 80.0, 1, f * v_c, True)
        assert (rows[-1, 5] > 0) == broken, (f, rows[-1])
        if broken:
            import numpy as np
            first = np.loadtxt(out / "breaks.txt", comments="#", ndmin=2)[0]
            assert (int(first[1]), int(first[2])) == tuple(sorted(c["first_beam"]))


def test_toughness_of_another_parameter_set(tmp):
    """--pot: the beams of a potential file. The set calibrated to the paper's rock has higher
    k_n, eps_c and a phi_c 14 times the paper's, so a crack's first break needs a higher
    pressure: measured 1.7-2.2 x the paper's constants' K_Ic at a = 6-12 (README)."""
    import json
    base = crack.toughness([4.0], [1], str(tmp / "paper"))["cases"][0]["K_Ic"]
    p = crack_cli(["toughness", "--a", "4", "--seeds", "1", "--pot", "huang2013_calibrated",
                   "--out", str(tmp / "cal")], 300)
    assert p.returncode == 0, p.stdout[-1500:] + p.stderr[-1500:]
    cal = json.load(open(tmp / "cal" / "crack.json"))["cases"][0]["K_Ic"]
    assert 1.3 < cal / base < 3.0


def test_a_path_that_breaks_in_tension_alone_is_tougher(tmp):
    """--tension: the path's beams without eq. 3's rotation term (phi_c 1e3). For the same
    packing, beams and crack, each beam's tau is then at most the paper's at every pressure,
    so the first break needs at least the paper's pressure: K_Ic at least as high (measured
    1.45 x at a = 4, seed 1), and that first beam reaches eq. 3's limit by its strain alone."""
    import numpy as np
    paper = crack.toughness([4.0], [1], str(tmp / "paper"), guided=True)["cases"][0]
    r = crack.toughness([4.0], [1], str(tmp / "tension"), guided=True, tension=True)
    assert r["tension_path"]
    c = r["cases"][0]
    assert c["K_Ic"] >= paper["K_Ic"] * (1.0 - 1e-9)
    # the probe's state scaled to p_c: the first beam's strain is its eps_c there (the rotation
    # term, phi s / 1e3, is below 1e-4 of tau for any rotation under 0.1)
    bonds = crack.read_dump(str(tmp / "tension" / "a4.0_s1" / "bonds.dump"))[:, 1:]
    s = c["p_c"] / c["p_probe"]
    i, j = sorted(c["first_beam"])
    row = bonds[(bonds[:, 0] == i) & (bonds[:, 1] == j)][0]
    assert s * row[2] == pytest.approx(row[6], rel=1e-4)
    breakable = bonds[:, 6] < 0.1    # the path's (eps_c 0.3 %; the rest 0.5)
    assert breakable.sum() > 20 and np.all(bonds[breakable, 7] == 1000.0)


def test_tension_rejects_the_sneddon_case(capsys):
    with pytest.raises(SystemExit):
        crack.main(["sneddon", "--tension"])
    assert "--tension is for the toughness and kgd cases" in capsys.readouterr().err


def test_a_crack_the_fluid_has_not_reached_holds_a_void_not_a_suction(tmp):
    # a crack cut to a = 4 and, 2 bond lengths ahead of its tip, one more cut bond that no
    # fluid reaches (matrix no: its two pores are in the system, joined to nothing); the crack
    # pressurised to about 2.5e-3 (unbreakable beams). The tip's field opens the isolated cut.
    # Without a cavitation floor its fluid keeps its volume, so its pressure falls to a suction
    # (measured -0.47 of the crack's pressure) that holds it nearly shut (opening 1.3e-4), and
    # fix hfrac/flow warns of it. With the floor at 0 it holds a void (the fluid lag) and
    # opens as dry rock would (measured 1.5e-3, 11 times as much): its two pores at the floor,
    # the void its fracture volume, the opening times a dual edge of about a bond length
    import math
    import numpy as np
    from hfrac.network import write_data
    from hfrac.packing import pack, write_triangles
    W, a = 80.0, 4.0
    net = pack(W, W, seed=1)
    c = 0.5 * W
    xy, b = net.xy, net.bonds
    y1, y2 = xy[b[:, 0], 1] - c, xy[b[:, 1], 1] - c
    crosses = y1 * y2 < 0
    xs = np.where(crosses, xy[b[:, 0], 0] - y1 * (xy[b[:, 1], 0] - xy[b[:, 0], 0]) /
                  np.where(crosses, y2 - y1, 1.0), np.inf) - c
    cut = crosses & (np.abs(xs) < a)
    iso = int(np.argmin(np.abs(xs - (a + 2.0))))
    assert not cut[iso] and 1.5 < xs[iso] - a < 2.5
    cut[iso] = True
    net.bonds = b[~cut]
    data = str(tmp / "crack.data")
    write_data(data, net, bond_types=np.ones(len(net.bonds), int), n_bond_types=2)
    write_triangles(data + ".triangles", net)
    i, j = b[iso] + 1
    d0 = float(np.linalg.norm(xy[j - 1] - xy[i - 1]))
    vol = 4.0 * math.pi * 1e-3 * a * a / crack.E_LATTICE
    opening, log = {}, {}
    for cav in ("no", "0"):
        out = tmp / f"cav_{cav}"
        out.mkdir()
        _, rows = crack.run_lmp(str(out), data, W, {
            "q": vol / 1e6, "dt": 1e6, "steps": 0, "matrix": "no", "por": 0.1, "cav": cav,
            "bc1": crack.UNBREAKABLE.format(seed=1), "bc2": crack.UNBREAKABLE.format(seed=1)})
        assert rows[-1, 2] > 1e-3    # the crack's pressure
        pos = {int(r[0]): r[1:3] for r in crack.read_dump(str(out / "final.dump"))}
        opening[cav] = float(np.linalg.norm(pos[j] - pos[i])) - d0
        log[cav] = open(out / "log.lammps").read()
    assert "suction of" in log["no"] and "suction of" not in log["0"]
    assert opening["0"] > 3.0 * opening["no"] > 0.0
    m = re.search(r"cavitation: (\d+) nodes at the floor \S+, void \(fluid lag\) (\S+)",
                  log["0"].split("Loop time")[1])
    assert int(m.group(1)) == 2
    assert 0.3 < float(m.group(2)) / opening["0"] < 2.0


@pytest.mark.parametrize("seed", [1, 3])
def test_kgd_toughness_regime(tmp, seed):
    # a crack cut to a0 = 4, guided along its line, fed at a constant rate, impermeable matrix,
    # fracture conductance high enough for the toughness regime (K_m > 4): it grows from its
    # cut in stick-slip (arrested at badly oriented beams while the pressure builds up, by up
    # to 30-50 % between advances). Against the K vertex with the toughness it propagates
    # against (K_I = p sqrt(pi L) in the states it advances from) the late half of the run is
    # within the stick-slip's amplitude, 30 %, on half-length and pressure in the mean
    # (measured at 7.5 bonds per wing: 7 % / 7 % on seed 1, 16 % / 7 % on seed 2, 22 % / 27 %
    # on seed 3; 9-12 % / 5-11 % at 16 bonds per wing), and that toughness lies at or above
    # the initiation toughness of a pre-cut tip (measured 1.06-1.5 x) and below twice it.
    # Leak-off is negligible (the matrix is impermeable: under 2 % of the injected volume)
    r = crack.kgd(4.0, 80.0, seed, str(tmp), crack.K_IC_GUIDED, steps=20)
    assert r["K_m"] > 4
    h = r["history"]
    assert h[-1]["broken"] >= 10 and h[-1]["L"] > 1.5 * 4.0
    assert max(x["leak_fraction"] for x in h) < 0.02
    assert 1.0 * crack.K_IC_GUIDED < r["K_prop"] < 2.0 * crack.K_IC_GUIDED
    assert abs(r["L_error_mean_Kprop"]) < 0.3 and abs(r["p_error_mean_Kprop"]) < 0.3
    # the profiles at a quarter, half, three quarters and the end of the run: once the crack
    # is past 1.5 times its cut (as for the errors above), the opening along it is Sneddon's
    # ellipse for the lattice's own tips and pressure within twice the lattice's elastic error
    # at this resolution (the Sneddon case's 5 % rms at 6 bond lengths; measured 3.0-5.0 % on
    # seed 1, 4.1-4.9 % on seed 3), and the fracture's pores hold one pressure, as at the K
    # vertex, within 10 % at the end (measured 0.4 % and 0.3 %; the transient flow into a
    # wing just opened spreads it by up to 6.5 % after an advance)
    assert [q["t"] for q in r["profiles"]] == [5.0, 10.0, 15.0, 20.0]
    past = [q for q in r["profiles"] if q["L"] > 1.5 * 4.0]
    assert len(past) >= 2 and all(q["opening_rms_sneddon"] < 0.1 for q in past)
    assert r["pressure_spread_end"] < 0.1
    assert not list(tmp.glob("prof.*"))    # the profiles' dumps are read and deleted


def test_kgd_far_in_the_toughness_regime(tmp):
    # K_m 50, a decade above the toughness regime's 5: the viscosity then dissipates nothing,
    # and the crack follows the K vertex as at the default K_m, within the same stick-slip
    # bounds. The rate is the K vertex's (its length at the end is lmax): the M vertex's
    # alone, used before for every --Km, left the K vertex at 1.3 bond lengths, inside the cut,
    # and nothing broke. Measured on seed 4: the same 19 beams as at K_m 5, errors against the
    # vertex with K_prop -14.7 % / +5.5 % (K_m 5: -14.6 % / +5.6 %)
    r = crack.kgd(4.0, 80.0, 1, str(tmp), crack.K_IC_GUIDED, steps=20, K_m=50.0)
    assert r["K_m"] == pytest.approx(50.0, rel=1e-9)
    h = r["history"]
    assert h[-1]["L_K"] == pytest.approx(0.3 * 0.5 * 80.0, rel=1e-6)
    assert h[-1]["broken"] >= 10 and h[-1]["L"] > 1.5 * 4.0
    assert 1.0 * crack.K_IC_GUIDED < r["K_prop"] < 2.0 * crack.K_IC_GUIDED
    assert abs(r["L_error_mean_Kprop"]) < 0.3 and abs(r["p_error_mean_Kprop"]) < 0.3


def test_kgd_confined(tmp):
    # --confine 5e-3: the sample and its held rim compressed by the biaxial strain that gives
    # this stress with the lattice's E' and nu (uniaxial tests, sd 1 %), relaxed before the
    # injection. The stress reached, measured as the held strips' forces over the width, is
    # the prescribed one within 3 % (the lattice's E and nu, and a finite random sample's
    # anisotropy; measured +0.2 % in y, -2 % in x). The vertices take the net pressure p - s_yy
    # (the crack opens once the fluid exceeds the stress: the first step's net pressure > 0).
    # The confinement alone breaks a path beam 18 bond lengths left of the centre (measured):
    # it is not the fluid's crack, and the half-length, from the cut out through broken beams
    # within a bond length of each other, leaves it out. Then the toughness regime under the
    # stress, as unconfined (test_kgd_toughness_regime): the late half within the stick-slip's
    # 30 % of the K vertex with the toughness the crack propagates against (measured -11.5 % /
    # +8.5 %), a toughness above the initiation K_Ic; the confinement raises it (measured 1.55
    # K_Ic here, 2.0 at 160 x 160; unconfined 1.06-1.5), below 2.5 times it; and the fluid in
    # the fracture at one pressure within 10 % at the end (measured 0.4 %)
    import numpy as np
    r = crack.kgd(4.0, 80.0, 1, str(tmp), crack.K_IC_GUIDED, steps=20, confine=5e-3)
    assert r["confining_stress_yy"] == pytest.approx(5e-3, rel=0.03)
    assert r["confining_stress_xx"] == pytest.approx(5e-3, rel=0.03)
    st = np.loadtxt(tmp / "steps.txt", ndmin=2)
    raw = st[st[:, 0] == 1.0][-1, 1]
    h = r["history"]
    assert h[0]["p"] == pytest.approx(raw - r["confining_stress_yy"], rel=1e-12)
    assert 0.0 < h[0]["p"] < 0.5 * r["confining_stress_yy"]
    br = np.loadtxt(tmp / "breaks.txt", comments="#", ndmin=2)
    x = br[:, 4] - 40.0
    assert np.any((br[:, 0] == 0) & (x < -2.0 * 4.0))    # broken by the confinement alone
    assert h[-1]["L_left"] < 0.5 * (-x.min())    # the left wing short of that break
    assert r["confinement_breaks"] == np.sum(br[:, 0] == 0) >= 1
    assert r["bonds_per_half_length_confinement"] < 4.0 + 1.0    # that break not joined to the cut
    assert r["K_m"] > 4
    assert h[-1]["broken"] >= 10 and h[-1]["L"] > 1.5 * 4.0
    assert 1.0 * crack.K_IC_GUIDED < r["K_prop"] < 2.5 * crack.K_IC_GUIDED
    assert abs(r["L_error_mean_Kprop"]) < 0.3 and abs(r["p_error_mean_Kprop"]) < 0.3
    assert r["pressure_spread_end"] < 0.1


def test_kgd_under_a_confinement_the_fluid_does_not_overcome(tmp, capsys):
    """--confine 5e-2, a decade above the paper's beams' 5e-3: the confinement alone breaks the
    path out from the cut's tips (measured 155 beams, a half-length of 24.5 bond lengths from a0 =
    4), and the fluid, fed at the rate that brings the K vertex to 12 bond lengths in 20 steps
    (its net pressure 2e-3 to 0.7e-3, a 25th to a 70th of the stress), never exceeds it. No
    toughness and no errors against the vertices come of that (before: a negative K_prop, and
    complex lengths of the vertex with it), and the run says why in a line."""
    r = crack.kgd(4.0, 80.0, 1, str(tmp), crack.K_IC_GUIDED, steps=20, confine=5e-2)
    err = capsys.readouterr().err
    assert "the fluid's pressure stayed below the confining stress" in err
    assert "the confinement alone broke" in err
    assert r["confining_stress_yy"] == pytest.approx(5e-2, rel=0.03)
    assert all(h["p"] < 0.0 for h in r["history"])
    assert r["bonds_per_half_length_confinement"] > 2.0 * 4.0
    assert r["confinement_breaks"] > 10
    for k in ("K_prop", "L_error_mean", "p_error_mean", "L_error_mean_Kprop",
              "p_error_mean_Kprop", "L_error_mean_M", "L_exponent"):
        assert r[k] is None, k


def test_kgd_a_decade_below_the_viscosity_regime_runs_through(tmp):
    """--Km 0.1 (80 x 80, the rate of 20 steps): the viscous pressure at the inlet, of the M
    vertex's order (p_net 0.048 there at t = 1), is about 3 % of E'. Before the open broken
    throats took the compliance floor from the first solve (fix hfrac/flow), the first solve
    put the step's volume into the pores' storage and the first relaxation stalled in step 1,
    a beam end rotated by pi against its chord. Now every relaxation reaches tol, the crack
    grows out of its cut (measured: 114 beams, 30 bond lengths per wing, far past the M vertex's
    12: the lattice at this size is out of that regime, examples/crack README), and the first
    step's net pressure lies within a factor 2 of the M vertex's (measured 0.78 of it)."""
    r = crack.kgd(4.0, 80.0, 1, str(tmp), crack.K_IC_GUIDED, steps=20, K_m=0.1)
    h = r["history"]
    assert r["K_m"] == pytest.approx(0.1, rel=1e-9)
    assert h[-1]["broken"] >= 10 and h[-1]["L"] > 1.5 * 4.0
    assert 0.5 < h[0]["p"] / h[0]["p_M"] < 2.0


def test_kgd_a_crack_short_of_its_measure_says_so(tmp, capsys):
    """The rate set by a toughness of 2e-3, under half the path's K_Ic: the fluid's volume at the
    end is 0.44 of the toughness run's, and the K vertex with the toughness the path propagates
    against (about 5.6e-3, unconfined) reaches only 12 (0.002 / 0.0056)^(2/3) = 6 = 1.5 a0 (the
    cut's first advance comes later still: measured 1.16 a0, 6 beams). The errors are measured
    past 1.5 a0 only: none, and the run says why."""
    r = crack.kgd(4.0, 80.0, 1, str(tmp), 0.002, steps=20)
    err = capsys.readouterr().err
    h = r["history"]
    assert h[-1]["broken"] > 0 and h[-1]["L"] <= 1.5 * 4.0
    assert "short of the 1.5 a0 past which its errors are measured" in err
    assert r["K_prop"] is None and r["L_error_mean"] is None and r["L_error_mean_Kprop"] is None


def test_kgd_with_the_calibrated_beams(tmp):
    """kgd --pot: the path and the rest of the lattice with the beams of the set calibrated to
    the paper's rock, the vertices with its E' (1.6) and K_Ic (7.95e-3, crack.LATTICES). It
    grows in stick-slip as the paper's constants do: the toughness it propagates against lies
    above the initiation toughness of a pre-cut tip and below twice it (measured 1.59 x on
    seed 1), and the late half of the run is within the stick-slip's 30 % of the K vertex with
    that toughness (measured -0.03 % / -1.4 % at 8 bonds per wing)."""
    import json
    p = crack_cli(["kgd", "--a", "4", "--width", "80", "--steps", "20", "--pot",
                   "huang2013_calibrated", "--out", str(tmp)], 300)
    assert p.returncode == 0, p.stdout[-1500:] + p.stderr[-1500:]
    r = json.load(open(tmp / "crack.json"))
    lat = crack.LATTICES["huang2013_calibrated"]
    assert r["pot"] == "huang2013_calibrated" and r["E"] == lat["E"] and r["K_Ic"] == lat["K_Ic"]
    assert r["K_m"] > 4
    h = r["history"]
    assert h[-1]["broken"] >= 10 and h[-1]["L"] > 1.5 * 4.0
    assert 1.0 * lat["K_Ic"] < r["K_prop"] < 2.0 * lat["K_Ic"]
    assert abs(r["L_error_mean_Kprop"]) < 0.3 and abs(r["p_error_mean_Kprop"]) < 0.3


def test_kgd_pot_needs_a_lattice_with_measured_constants(capsys):
    # huang2013_E1.6 is a potential file, but its E' and K_Ic are not in crack.LATTICES
    with pytest.raises(SystemExit):
        crack.main(["kgd", "--pot", "huang2013_E1.6"])
    err = capsys.readouterr().err.strip().splitlines()
    assert "kgd --pot needs the lattice's E', nu and K_Ic (crack.LATTICES)" in err[-1]


@pytest.mark.parametrize("bad", ["-1e-3", "0.2", "nan"])
def test_kgd_confine_rejects_a_bad_stress(bad, capsys):
    # a negative stress would be silently ignored, one of 0.1 E' or more compresses the sample
    # by more than 7.6 % (the box scale would reach 0 at 1.7 E'): a one-line error
    with pytest.raises(SystemExit):
        crack.main(["kgd", f"--confine={bad}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert "--confine must be >= 0 and below 0.1 E'" in err[-1]


def test_matrix_no_solves_the_fractures_alone(tmp):
    # fix hfrac/flow matrix no: no flow through intact rock, the system over the fractures'
    # nodes only. On a breaking crack in a matrix of lambda 1e-8 the two differ by the leak-off
    # through intact rock, about 1e-8 x 50 throats x p per step against the 0.06 injected:
    # under 1e-5 of the pressure, with the same breaks, on 1 and 2 ranks
    import numpy as np
    wd = tmp / "pack"
    wd.mkdir()
    data, cuts, xy0, bond, _ = crack.cracked_packing(str(wd), 40.0, 4.0, 1, guided=True)
    v = dict(q=0.06, dt=1.0, steps=6, lam=1e-8, km=1e-18, por=0.1, couple=1e-6,
             bc1=crack.UNBREAKABLE.format(seed=1), bc2=crack.HUANG2013.format(seed=1))
    rows, breaks = {}, {}
    for m, np_ in (("yes", 1), ("no", 1), ("no", 2)):
        out = tmp / f"{m}{np_}"
        out.mkdir()
        _, rows[m, np_] = crack.run_lmp(str(out), data, 40.0, dict(v, matrix=m), np_)
        breaks[m, np_] = np.loadtxt(out / "breaks.txt", comments="#", ndmin=2)[:, 1:3].tolist()
    assert len(breaks["yes", 1]) >= 3    # the crack grows
    for key in (("no", 1), ("no", 2)):
        assert breaks[key] == breaks["yes", 1]
        p, p0 = rows[key][1:, 2], rows["yes", 1][1:, 2]
        assert np.abs(p - p0).max() < 1e-5 * np.abs(p0).max()    # measured 1.3e-7
    assert np.abs(rows["no", 2][1:, 2] - rows["no", 1][1:, 2]).max() < 1e-9 * np.abs(p0).max()


def test_a_node_at_the_floor_does_not_hold_the_coupling_back(tmp):
    """KGD with the calibrated beams at K_m 0.3 under a confinement of 0.01 (120 x 120, the rate
    of 30 steps; its first 2, about 3 minutes beside another run): the closed, confined cut's
    pressures are small (2.5e-5), and a node at the cavitation floor, left at -3.6e-10 by its pin's leak at every
    solve, was taken for a change of 1.4e-5 of them, above couple tol 1e-6, while the merit was
    at rounding: the coupling of step 1 cycled through its 6 cuts and stopped. The change is now
    that of the pressures as the next iterate takes them, on the floor (doc: fix hfrac/flow,
    Coupling), and the steps converge."""
    p = crack_cli(["kgd", "--a", "5", "--width", "120", "--steps", "30", "--run-steps", "2",
                   "--Km", "0.3", "--pot", "huang2013_calibrated", "--confine", "0.01",
                   "--out", str(tmp)], 600)
    assert p.returncode == 0, p.stdout[-1500:] + p.stderr[-1500:]
    import numpy as np
    st = np.loadtxt(tmp / "steps.txt", ndmin=2)
    assert st[:, 0].max() == pytest.approx(2 * st[st[:, 0] > 0, 0].min())    # both steps ran


def confined_kgd(tmp, confine, run_steps, timeout):
    """The calibrated KGD at K_m 0.3 on 120 x 120 (packing 1, a0 5, the rate of 30 steps) under
    this confinement, its first run_steps steps: the measured stress s_yy (within 3 % of the
    prescribed) and steps.txt."""
    import numpy as np
    p = crack_cli(["kgd", "--a", "5", "--width", "120", "--steps", "30", "--run-steps",
                   str(run_steps), "--Km", "0.3", "--pot", "huang2013_calibrated", "--confine",
                   str(confine), "--out", str(tmp)], timeout)
    assert p.returncode == 0, p.stdout[-1500:] + p.stderr[-1500:]
    s_yy = float(np.loadtxt(tmp / "confine.txt")[0])
    assert s_yy == pytest.approx(confine, rel=0.03)
    return s_yy, np.loadtxt(tmp / "steps.txt", ndmin=2)


def test_a_cut_closed_by_a_confinement_opens_in_the_first_step(tmp):
    """KGD with the calibrated beams at K_m 0.3 under 0.005 (120 x 120, packing 1, the rate of 30
    steps; its first step, about 16 s): the confinement closes the cut (its discs closer
    than their bonds' length), so its volume does not follow the pressure until the
    pressure undoes the closure, and its secant compliance is 0. With beta 0 there the
    first solve put the step's injected volume into the pores' storage (p 3.3, 660 times
    the stress) and the relaxation under it stopped at residual 0.134 after 100 iterations.
    With the closed throats' compliance as beta's floor (doc: fix hfrac/flow, Coupling) the
    step converges. The cut opens: the fluid's pressure exceeds the stress that closed it,
    and at the source its faces stand apart by at least the mean opening that the fluid in
    the fractures (injected less the matrix's) needs over the cut's length 2 a0, since no
    beam broke and the opening is largest at the source (measured 0.074 against 0.027). The
    faces' gap is taken from the discs' positions (final.dump against crack.data), not from
    the flow's accounting, which balances by construction."""
    import numpy as np
    s_yy, st = confined_kgd(tmp, 0.005, 1, 600)
    # per step (st): time, crack pressure, injected, matrix storage, ...
    row = st[st[:, 0] == 1.0][0]
    assert row[1] > s_yy
    assert row[3] < 0.1 * row[2]
    assert not open(tmp / "breaks.txt").read().split("\n", 1)[1].strip()    # no beam broke
    # the gap across the cut (y = 60) at the source (x = 60): the mean displacement in y of the
    # discs within a bond length above it less that of those below, from their rest positions
    lines = open(tmp / "crack.data").read().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Atoms")) + 2
    rest = {}
    for ln in lines[k:]:
        w = ln.split()
        if not w:
            break
        rest[int(w[0])] = (float(w[5]), float(w[6]))    # id type mol diameter density x y z
    dump = open(tmp / "final.dump").read().splitlines()
    k = next(i for i, ln in enumerate(dump) if ln.startswith("ITEM: ATOMS")) + 1
    dy = {int(ln.split()[0]): float(ln.split()[2]) - rest[int(ln.split()[0])][1]
          for ln in dump[k:]}
    near = [t for t, (x, y) in rest.items() if abs(x - 60.0) < 1.0 and abs(y - 60.0) < 1.2]
    up = [dy[t] for t in near if rest[t][1] > 60.0]
    down = [dy[t] for t in near if rest[t][1] < 60.0]
    assert up and down
    gap = np.mean(up) - np.mean(down)
    assert gap > (row[2] - row[3]) / (2 * 5.0)


def test_a_cut_that_shuts_again_within_a_step_converges(tmp):
    """The same under 0.02 (0.9 of the set's compressive strength), its first 2 steps (about
    4 minutes): in step 2 a coupling iterate left the cut wide open with the pressures at the
    floor, the next relaxation shut it again, and the solve after it, with beta 0 at the shut
    throats, gave pressure forces of 7.2 f_ref, under which the relaxation stopped at residual
    0.475 (with the closed throats' compliance at the first step only). With it as a floor at
    every solve both steps converge, and the cut stays open: the pressure above the stress."""
    import numpy as np
    s_yy, st = confined_kgd(tmp, 0.02, 2, 900)
    assert st[:, 0].max() == pytest.approx(2 * st[st[:, 0] > 0, 0].min())    # both steps ran
    assert np.all(st[st[:, 0] > 0, 1] > s_yy)


def test_run_steps_out_of_range_is_refused():
    for argv in (["kgd", "--steps", "10", "--run-steps", "0"],
                 ["kgd", "--steps", "10", "--run-steps", "11"], ["sneddon", "--run-steps", "2"]):
        p = crack_cli(argv, 60)
        assert p.returncode == 2
        assert "--run-steps is for kgd and must lie in [1, --steps = " in p.stderr.splitlines()[-1]


@pytest.mark.parametrize("argv, says", [
    (["kgd", "--steps", "0"], "--steps must be at least 1"),
    (["sneddon", "--width", "0"], "--a and --width positive"),
    (["toughness", "--a", "6", "-1"], "--a and --width positive"),
])
def test_bad_lengths_and_steps_stop_with_one_line(argv, says, tmp_path, capsys):
    refused(crack.main, argv + ["--out", str(tmp_path / "out")], says, capsys,
            str(tmp_path / "out"))
