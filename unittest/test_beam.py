"""bond_style hfrac/beam and pair_style hfrac/contact inside LAMMPS (issue 2)."""
import math

import numpy as np
import pytest

from conftest import (BOND_COEFF, commands, header, lammps_error, new_lmp, read_dump_atoms,
                      read_dump_local, run_lmp)
from hfrac import Network, triangular_lattice, write_data


def random_network(rng, n):
    """n discs in a loose random cluster; a bonded chain plus random extra bonds."""
    xy = np.zeros((n, 2))
    for i in range(1, n):
        ang = rng.uniform(0, 2 * np.pi)
        xy[i] = xy[rng.integers(0, i)] + rng.uniform(0.8, 1.2) * np.array([np.cos(ang), np.sin(ang)])
    bonds = {(i - 1, i) for i in range(1, n)}
    for _ in range(n):
        a, b = sorted(rng.choice(n, 2, replace=False))
        if np.linalg.norm(xy[a] - xy[b]) < 2.0:
            bonds.add((a, b))
    r = rng.uniform(0.35, 0.6, n)
    lo, hi = xy.min(0) - 5, xy.max(0) + 5
    return Network(xy, r, np.array(sorted(bonds)), (lo[0], hi[0], lo[1], hi[1]))


def energy_and_gradient(lmp, ids):
    """Energy, forces and torques ordered by atom id (atoms may be sorted during setup)."""
    lmp.command("run 0 post no")
    e = lmp.get_thermo("pe")
    n = lmp.extract_global("nlocal")
    f = lmp.numpy.extract_atom("f")[:n]
    t = lmp.numpy.extract_atom("torque")[:n]
    order = np.argsort(lmp.numpy.extract_atom("id")[:n])
    return e, f[order, :2].copy(), t[order, 2].copy()


def set_state(lmp, ids, xy, theta):
    ids = lmp.numpy.extract_atom("id")[: lmp.extract_global("nlocal")]
    x = lmp.numpy.extract_atom("x")
    q = lmp.numpy.extract_atom("quat")
    for k, tag in enumerate(ids):
        x[k, :2] = xy[tag - 1]
        q[k] = [math.cos(theta[tag - 1] / 2), 0, 0, math.sin(theta[tag - 1] / 2)]


@pytest.mark.parametrize("seed", range(6))
def test_forces_torques_are_energy_derivatives(tmp, lmps, seed):
    """Finite differences of the reported energy against forces and torques, 2-10 discs."""
    rng = np.random.default_rng(seed)
    n = 2 + (seed * 7) % 9
    net = random_network(rng, n)
    write_data(tmp / "net.data", net)
    lmp = lmps()
    commands(lmp, header(tmp / "net.data"))
    lmp.command("run 0 post no")    # the reference state is the one read
    ids = lmp.numpy.extract_atom("id")[: lmp.extract_global("nlocal")].copy()
    xy = net.xy + rng.uniform(-0.03, 0.03, net.xy.shape)
    th = rng.uniform(-0.03, 0.03, n)
    set_state(lmp, ids, xy, th)
    e0, f, t = energy_and_gradient(lmp, ids)
    assert e0 > 0
    scale = max(np.abs(f).max(), np.abs(t).max())
    h = 1e-6
    for i in range(n):
        for k in range(3):
            grad = []
            for s in (+1, -1):
                xy2, th2 = xy.copy(), th.copy()
                if k < 2:
                    xy2[i, k] += s * h
                else:
                    th2[i] += s * h
                set_state(lmp, ids, xy2, th2)
                grad.append(energy_and_gradient(lmp, ids)[0])
            fd = -(grad[0] - grad[1]) / (2 * h)
            got = f[i, k] if k < 2 else t[i]
            assert abs(got - fd) < 1e-6 * scale, (i, k, got, fd)


def test_triangular_lattice_moduli(tmp, lmps):
    """Relaxed uniaxial stress on a regular lattice gives E_2D and nu_2D of REFERENCE.md (1 %)."""
    net = triangular_lattice(16, 16, spacing=1.0, periodic=(True, True))
    write_data(tmp / "lat.data", net)
    lmp = lmps()
    commands(lmp, header(tmp / "lat.data", boundary="p p p",
                         bond_coeff="bond_coeff * kn 1.0 0.0 ratio 0.2 Phi 0.0"))
    lmp.command("thermo_style custom step pe pxx pyy")
    lmp.command("run 0 post no")
    ly0 = lmp.extract_box()[1][1] - lmp.extract_box()[0][1]
    exx = 1e-4
    commands(lmp, f"""
change_box all x scale {1 + exx} remap
fix relax all box/relax y 0.0 vmax 1e-5
min_modify line quadratic
minimize 0.0 1e-16 10000 100000
""")
    lmp.command("run 0 post no")
    pxx, pyy = lmp.get_thermo("pxx"), lmp.get_thermo("pyy")
    ly = lmp.extract_box()[1][1] - lmp.extract_box()[0][1]
    eyy = ly / ly0 - 1
    a = 0.2
    E_ref, nu_ref = 2 * math.sqrt(3) * (1 + a) / (3 + a), (1 - a) / (3 + a)
    assert abs(pyy) < 1e-3 * abs(pxx)
    E, nu = -pxx / exx, -eyy / exx
    assert E == pytest.approx(E_ref, rel=0.01)
    assert nu == pytest.approx(nu_ref, rel=0.01)


def perturbed_lattice(nx=20, ny=20, seed=3):
    rng = np.random.default_rng(seed)
    net = triangular_lattice(nx, ny, spacing=1.0, periodic=(False, False))
    net.xy = net.xy + rng.uniform(-0.1, 0.1, net.xy.shape)
    net.radius = rng.uniform(1 / 3, 2 / 3, net.n) * 1.0
    return net


STATE = """
run 0 post no
displace_atoms all random 0.02 0.02 0 8123 units box
variable th atom 1.5*sin(3.1*x+1.7*y)
set group all quat 0 0 1 v_th
"""

CONSTANTS = """
compute b all bond/local dist engpot b1 b2 b3 b4 b5 b6 b7
compute p all property/local batom1 batom2
dump bl all local 1 bonds.txt c_p[1] c_p[2] c_b[*]
dump_modify bl format float %.17g
dump fa all custom 1 atoms.txt id fx fy tqz
dump_modify fa format float %.17g
"""


def sorted_bonds(a):
    a = a.copy()
    lo = np.minimum(a[:, 0], a[:, 1])
    hi = np.maximum(a[:, 0], a[:, 1])
    a[:, 0], a[:, 1] = lo, hi
    return a[np.lexsort((a[:, 1], a[:, 0]))]


def test_constants_and_forces_across_ranks_newton_restart(tmp):
    """Per-bond constants identical for 1, 2, 4 ranks and after a restart; forces and torques
    identical (1e-12 relative) with newton_bond on and off and 1, 2, 4 ranks."""
    write_data(tmp / "net.data", perturbed_lattice())
    results = {}
    for newton in ("on", "off"):
        for np_ in (1, 2, 4):
            d = tmp / f"{newton}{np_}"
            d.mkdir()
            run_lmp(header(tmp / "net.data", newton=newton) + STATE + CONSTANTS +
                    "run 0\nwrite_restart state.restart\n", d, np_)
            results[(newton, np_)] = (sorted_bonds(read_dump_local(d / "bonds.txt")),
                                      read_dump_atoms(d / "atoms.txt"))
    b0, a0 = results[("on", 1)]
    assert len(b0) > 1000
    fscale = np.abs(a0[:, 1:]).max()
    assert fscale > 0
    for key, (b, a) in results.items():
        np.testing.assert_array_equal(b[:, :2], b0[:, :2])
        np.testing.assert_array_equal(b[:, 8:11], b0[:, 8:11], err_msg=str(key))    # kn, epsc, phic
        np.testing.assert_allclose(a[:, 1:], a0[:, 1:], rtol=0, atol=1e-12 * fscale, err_msg=str(key))

    # restart: same constants, and the same forces (reference state and rotations restored)
    d = tmp / "restart"
    d.mkdir()
    run_lmp(f"read_restart {tmp / 'on2' / 'state.restart'}\n" + BOND_COEFF.replace("*", "*", 1) +
            "\npair_coeff * * 1.0\n" + CONSTANTS + "run 0\n", d, 2)
    b, a = sorted_bonds(read_dump_local(d / "bonds.txt")), read_dump_atoms(d / "atoms.txt")
    np.testing.assert_array_equal(b[:, 8:11], b0[:, 8:11])
    np.testing.assert_allclose(a[:, 1:], a0[:, 1:], rtol=0, atol=1e-12 * fscale)

    # statistics of the draws: mean within 4 standard errors, sd within 4 of its standard errors
    for col, (mean, sd) in zip((8, 9, 10), ((1.0, 0.1), (0.003, 0.0003), (0.005, 0.0005))):
        v = b0[:, col]
        n = len(v)
        assert abs(v.mean() - mean) < 4 * sd / math.sqrt(n)
        assert abs(v.std() - sd) < 4 * sd / math.sqrt(2 * n)
        assert (v > 0).all()


def test_uniform_constants_with_zero_sd(tmp):
    write_data(tmp / "net.data", perturbed_lattice(6, 6))
    run_lmp(header(tmp / "net.data", bond_coeff="bond_coeff * kn 1.3 0 epsc 0.002 0 phic 0.004 0")
            + CONSTANTS + "run 0\n", tmp)
    b = read_dump_local(tmp / "bonds.txt")
    assert (b[:, 8] == 1.3).all() and (b[:, 9] == 0.002).all() and (b[:, 10] == 0.004).all()


def test_write_data_read_data_keeps_reference(tmp):
    """A stressed state written with write_data and read back gives the same forces."""
    write_data(tmp / "net.data", perturbed_lattice(8, 8))
    move = "run 0 post no\ndisplace_atoms all random 0.02 0.02 0 77 units box\n"
    run_lmp(header(tmp / "net.data") + move + CONSTANTS.split("dump fa")[0] +
            "dump fa all custom 1 atoms.txt id fx fy tqz\ndump_modify fa format float %.17g\n"
            "run 0\nwrite_data stressed.data\n", tmp)
    a0 = read_dump_atoms(tmp / "atoms.txt")
    d = tmp / "again"
    d.mkdir()
    text = header(tmp / "stressed.data").replace(
        f"read_data {tmp / 'stressed.data'}",
        f"read_data {tmp / 'stressed.data'} fix HFRAC_REF NULL HFRAC_REF")
    run_lmp(text + "dump fa all custom 1 atoms.txt id fx fy tqz\ndump_modify fa format float %.17g\n"
            "run 0\n", d)
    a = read_dump_atoms(d / "atoms.txt")
    fscale = np.abs(a0[:, 1:3]).max()
    assert fscale > 1e-4
    np.testing.assert_allclose(a[:, 1:], a0[:, 1:], rtol=0, atol=1e-12 * fscale)


def two_discs(tmp, lmps, d, bonded, r=0.5, kc=2.0):
    net = Network(np.array([[0.0, 0.0], [d, 0.0]]), np.array([r, r]),
                  np.array([[0, 1]]) if bonded else np.zeros((0, 2), dtype=int), (-5, 5, -5, 5))
    write_data(tmp / "two.data", net)
    lmp = lmps()
    commands(lmp, header(tmp / "two.data", kc=kc))
    return lmp


def force_on_disc2(lmp, x2):
    """Place disc 2 at x = x2, recompute, and return the x force on it."""
    ids = lmp.numpy.extract_atom("id")
    lmp.numpy.extract_atom("x")[ids == 2, 0] = x2
    lmp.command("run 0 post no")
    return lmp.numpy.extract_atom("f")[lmp.numpy.extract_atom("id") == 2, 0][0]


def test_contact_repels_unbonded_only(tmp, lmps):
    kc = 2.0
    # never bonded, reference distance 1.2 > r_i + r_j = 1.0: contact at 1.0
    lmp = two_discs(tmp, lmps, 1.2, bonded=False, kc=kc)
    lmp.command("run 0 post no")
    # linear beyond the stiffness onset w = 1e-3 d_c: force k_c (delta - w/2)
    w = 1e-3 * 1.0
    assert force_on_disc2(lmp, 0.9) == pytest.approx(kc * (0.1 - w / 2), rel=1e-12)
    assert lmp.get_thermo("epair") == pytest.approx(kc * ((0.1 - w / 2) ** 2 / 2 + w * w / 24),
                                                    rel=1e-12)
    # reference distance 0.8 < 1.0 (overlapping packing): stress-free at 0.8, contact below it
    lmp = two_discs(tmp, lmps, 0.8, bonded=False, kc=kc)
    lmp.command("run 0 post no")
    assert lmp.get_thermo("pe") == 0.0
    w = 1e-3 * 0.8
    assert force_on_disc2(lmp, 0.75) == pytest.approx(kc * (0.05 - w / 2), rel=1e-12)
    # inside the onset the force is k_c delta^2 / (2 w): continuous force and stiffness
    assert force_on_disc2(lmp, 0.8 - 0.5 * w) == pytest.approx(kc * w / 8, rel=1e-9)
    # bonded and compressed: only the beam acts
    lmp = two_discs(tmp, lmps, 1.0, bonded=True, kc=kc)
    lmp.command("run 0 post no")
    kn = force_on_disc2(lmp, 0.9) / 0.1
    assert lmp.get_thermo("epair") == 0.0
    assert 0.5 < kn < 1.5    # k_n ~ N(1, 0.1), not k_n + k_c


BAD = [
    ("bond_style hfrac/beam foo", "Unknown bond_style hfrac/beam keyword foo"),
    ("bond_style hfrac/beam d0 wrong", "Unknown bond_style hfrac/beam d0 value wrong"),
    ("bond_style hfrac/beam d0", "Illegal bond_style hfrac/beam d0 command: missing argument"),
    ("bond_style hfrac/beam compression maybe", "Expected boolean parameter instead of 'maybe'"),
    ("bond_coeff 1 kn 1.0", "Illegal bond_coeff hfrac/beam kn command: missing argument"),
    ("bond_coeff 1 kn -1 0", "bond_coeff hfrac/beam kn mean must lie in (0, 1e12], not -1"),
    ("bond_coeff 1 kn 1e308 0", "bond_coeff hfrac/beam kn mean must lie in (0, 1e12], not 1e+308"),
    ("bond_coeff 1 kn 1 1e308", "bond_coeff hfrac/beam standard deviations must not exceed their means"),
    ("bond_coeff 1 kn nan 0", "Expected floating point parameter instead of 'nan'"),
    ("bond_coeff 1 kn 1 1e400", "Floating point number 1e400 in input script or data file is out of range"),
    ("bond_coeff 1 ratio 1e308", "bond_coeff hfrac/beam ratio must be <= 1e3, not 1e+308"),
    ("bond_coeff 1 Phi 1e308", "bond_coeff hfrac/beam Phi must be <= 1e3, not 1e+308"),
    ("bond_coeff 1 epsc 2 0", "bond_coeff hfrac/beam epsc mean must be < 1, not 2"),
    ("bond_coeff 1 phic 1 2", "bond_coeff hfrac/beam standard deviations must not exceed their means"),
    ("bond_coeff 1 kn 1 -0.1", "bond_coeff hfrac/beam standard deviations must be >= 0"),
    ("bond_coeff 1 epsc 0 0", "bond_coeff hfrac/beam epsc mean must be > 0, not 0"),
    ("bond_coeff 1 Phi -1", "bond_coeff hfrac/beam Phi must be >= 0, not -1"),
    ("bond_coeff 1 seed 0", "bond_coeff hfrac/beam seed must be > 0, not 0"),
    ("bond_coeff 1 foo 3", "Unknown bond_coeff hfrac/beam keyword foo"),
    ("bond_coeff 1 kn abc 0.1", "Expected floating point parameter instead of 'abc'"),
    ("bond_coeff 3 kn 1 0", "Numeric index 3 is out of bounds (1-1)"),
    ("pair_style hfrac/contact 2.0", "Unknown pair_style hfrac/contact keyword 2.0"),
    ("pair_style hfrac/contact onset 2", "Pair style hfrac/contact onset must be in (0, 1), not 2"),
    ("pair_coeff * * -1", "Pair_coeff hfrac/contact kc must lie in [0, 1e12], not -1"),
    ("pair_coeff * * 1e300", "Pair_coeff hfrac/contact kc must lie in [0, 1e12], not 1e+300"),
    ("pair_coeff * *", "Pair_coeff hfrac/contact needs: I J kc (got 2 arguments)"),
]


@pytest.mark.parametrize("line,message", BAD)
def test_bad_input_gives_one_line_error(tmp, line, message):
    write_data(tmp / "net.data", perturbed_lattice(3, 3))
    text = header(tmp / "net.data")
    style = line.split()[0]
    if style in ("bond_style", "pair_style"):
        text = text.replace(f"{style} hfrac/{'beam' if style == 'bond_style' else 'contact'}", line)
    else:
        text += line + "\n"
    text += "run 0\n"
    err = lammps_error(text, tmp)
    assert message in err, err


@pytest.mark.parametrize("change,message", [
    (("dimension 2", "dimension 3"), "requires dimension 2 (3d is not implemented)"),
    (("comm_modify vel yes", ""), "requires comm_modify vel yes"),
    (("special_bonds lj 0 1 1", "special_bonds lj 1 1 1"), "requires special_bonds lj 0 1 1"),
    (("coul 1 1 1", "coul 0 1 1"), "requires special_bonds lj 0 1 1 coul 1 1 1"),
])
def test_bad_setup_gives_one_line_error(tmp, change, message):
    write_data(tmp / "net.data", perturbed_lattice(3, 3))
    text = header(tmp / "net.data").replace(*change) + "run 0\n"
    err = lammps_error(text, tmp)
    assert message in err, err
