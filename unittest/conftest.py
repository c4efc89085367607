"""Shared helpers for the HFRAC pytest suite. Run through ./hfrac test, which sets the
environment (plugin path, lammps module, Open MPI as root)."""
import os
import sys

import numpy as np
import pytest

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(TOP, "python"))

from lammps import lammps  # noqa: E402

from hfrac import run  # noqa: E402
from hfrac.run import BOND_COEFF, header as run_header  # noqa: E402


def header(data, newton="on", boundary="f f p", bond_style="hfrac/beam", kc=1.0,
           bond_coeff=BOND_COEFF):
    """Input lines that read a 2D disc network with the HFRAC styles (newton pair on, bond
    newton), energies unnormalised in the thermo output."""
    return "\n" + run_header(data, f"on {newton}", boundary, bond_style, kc, bond_coeff) + \
        "thermo_style custom step pe ebond epair\nthermo_modify norm no\n"


def mirror_lattice(nx, ny, m, half):
    """A regular triangular lattice of nx x ny discs, symmetric about row m, with its triangles
    (every 3-cycle of the bonds) and bond types; half: rows m.. only, its axis beams (both ends
    on row m) of type 2 (to be given half stiffness). Returns the Network and the bond types."""
    import math
    from hfrac import Network, triangular_lattice
    net = triangular_lattice(nx, ny, periodic=(False, False))
    adj = [set() for _ in range(net.n)]
    for i, j in net.bonds:
        adj[i].add(j)
        adj[j].add(i)
    tri = np.array(sorted({tuple(sorted((i, j, k))) for i in range(net.n) for j in adj[i]
                           for k in adj[i] & adj[j]}))
    row = np.round(net.xy[:, 1] / (math.sqrt(3) / 2)).astype(int)
    btypes = np.ones(len(net.bonds), dtype=int)
    if half:
        keep = row >= m
        new = -np.ones(net.n, dtype=int)
        new[keep] = np.arange(keep.sum())
        b = net.bonds[keep[net.bonds[:, 0]] & keep[net.bonds[:, 1]]]
        tri = new[tri[keep[tri].all(axis=1)]]
        net = Network(net.xy[keep], net.radius[keep], new[b], net.box)
        row = row[keep]
        btypes = np.where((row[net.bonds[:, 0]] == m) & (row[net.bonds[:, 1]] == m), 2, 1)
    net.triangles = tri
    return net, btypes


def new_lmp():
    return lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])


def commands(lmp, text):
    for line in text.strip().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            lmp.command(line)


def run_lmp(text, tmp_path, np_=1, name="in.test", check=True):
    """Run the lmp binary (under mpirun when np_ > 1) on an input text; returns the process."""
    inp = tmp_path / name
    inp.write_text(text)
    p, _ = run.lmp(["-in", str(inp), "-log", "none", "-nocite"], tmp_path, np_, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"lmp failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}")
    return p


clean_env = run.clean_env


def lammps_error(text, tmp_path):
    """Run an input expected to fail; return the ERROR line."""
    p = run_lmp(text, tmp_path, check=False)
    assert p.returncode != 0, "expected an error, the run succeeded"
    lines = [l for l in (p.stdout + p.stderr).splitlines() if l.startswith("ERROR")]
    assert lines, p.stdout[-2000:] + p.stderr[-2000:]
    return lines[0]


def last_snapshot(path, item):
    """Rows of the last 'ITEM: <item>' block of a LAMMPS dump file, as a float array."""
    rows, block = [], None
    with open(path) as f:
        for line in f:
            if line.startswith("ITEM:"):
                block = [] if line.startswith(f"ITEM: {item}") else None
                if block is not None:
                    rows = block
            elif block is not None and line.strip():
                block.append([float(v) for v in line.split()])
    return np.array(rows)


def read_dump_local(path):
    """Last snapshot of a dump local file."""
    return last_snapshot(path, "ENTRIES")


def read_dump_atoms(path):
    """Last snapshot of a dump custom file (first column id) sorted by id."""
    a = last_snapshot(path, "ATOMS")
    return a[np.argsort(a[:, 0])]


@pytest.fixture
def tmp(tmp_path):
    return tmp_path


@pytest.fixture
def lmps():
    """Factory of LAMMPS instances. LAMMPS registers a plugin's styles in one live instance only,
    so making a new instance closes the previous one, and the last is closed after the test."""
    made = []

    def make():
        if made:
            made.pop().close()
        made.append(new_lmp())
        return made[-1]

    yield make
    for lmp in reversed(made):
        lmp.close()


def refused(main, argv, says, capsys, out):
    """A driver's main(argv) stops with exit code 2 (argparse's error) on one line that says
    `says`, before anything is written to out."""
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert says in capsys.readouterr().err.strip().splitlines()[-1]
    assert not os.path.exists(out) or not os.listdir(out)    # nothing run
