"""Bonded disc networks and their LAMMPS data files (atom_style bpm/sphere, 2D)."""
import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Network:
    """Discs (centres xy, radii) joined by bonds (pairs of 0-based indices) in a box."""
    xy: np.ndarray
    radius: np.ndarray
    bonds: np.ndarray
    box: tuple  # (xlo, xhi, ylo, yhi)
    periodic: tuple = (False, False)
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=int))

    @property
    def n(self):
        return len(self.xy)


def triangular_lattice(nx, ny, spacing=1.0, periodic=(True, True), radius=None):
    """Regular triangular lattice of nx * ny discs (ny even when periodic in y), each bonded to its
    six neighbours. Radii default to half the spacing (touching discs)."""
    if periodic[1] and ny % 2:
        raise ValueError("ny must be even for a lattice periodic in y")
    h = spacing * math.sqrt(3.0) / 2.0
    idx = np.arange(nx * ny).reshape(ny, nx)
    xy = np.array([[(i + 0.5 * (j % 2)) * spacing, j * h] for j in range(ny) for i in range(nx)])
    bonds = set()
    for j in range(ny):
        for i in range(nx):
            a = idx[j, i]
            # east, and the two neighbours in the row above
            cand = [(i + 1, j)]
            if j % 2 == 0:
                cand += [(i - 1, j + 1), (i, j + 1)]
            else:
                cand += [(i, j + 1), (i + 1, j + 1)]
            for ii, jj in cand:
                if periodic[0]:
                    ii %= nx
                if periodic[1]:
                    jj %= ny
                if 0 <= ii < nx and 0 <= jj < ny:
                    b = idx[jj, ii]
                    if a != b:
                        bonds.add((min(a, b), max(a, b)))
    lo = -0.25 * spacing
    box = (lo, lo + nx * spacing, -0.5 * h, -0.5 * h + ny * h) if any(periodic) else \
        (xy[:, 0].min() - spacing, xy[:, 0].max() + spacing,
         xy[:, 1].min() - spacing, xy[:, 1].max() + spacing)
    if not periodic[0] and periodic[1]:
        box = (xy[:, 0].min() - spacing, xy[:, 0].max() + spacing, box[2], box[3])
    if periodic[0] and not periodic[1]:
        box = (box[0], box[1], xy[:, 1].min() - spacing, xy[:, 1].max() + spacing)
    r = np.full(len(xy), 0.5 * spacing if radius is None else radius)
    return Network(xy, r, np.array(sorted(bonds), dtype=int), box, tuple(periodic))


def write_data(path, net, density=1.0, bond_types=None, atom_types=None, n_bond_types=None):
    """Write a LAMMPS data file for atom_style bpm/sphere in 2D. Atom IDs are index + 1. The
    header declares n_bond_types bond types (default: the largest of bond_types)."""
    n = net.n
    nb = len(net.bonds)
    btype = np.ones(nb, dtype=int) if bond_types is None else np.asarray(bond_types)
    atype = np.ones(n, dtype=int) if atom_types is None else np.asarray(atom_types)
    xlo, xhi, ylo, yhi = net.box
    with open(path, "w") as f:
        f.write("HFRAC disc network\n\n")
        f.write(f"{n} atoms\n{int(atype.max())} atom types\n")
        ntypes = n_bond_types or (int(btype.max()) if nb else 1)
        f.write(f"{nb} bonds\n{ntypes} bond types\n\n")
        f.write(f"{xlo:.17g} {xhi:.17g} xlo xhi\n{ylo:.17g} {yhi:.17g} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        f.write("Atoms # bpm/sphere\n\n")
        for i in range(n):
            # atom-ID molecule-ID atom-type diameter density x y z
            f.write(f"{i + 1} 1 {atype[i]} {2 * net.radius[i]:.17g} {density:.17g} "
                    f"{net.xy[i, 0]:.17g} {net.xy[i, 1]:.17g} 0\n")
        if nb:
            f.write("\nBonds\n\n")
            for k, (a, b) in enumerate(net.bonds):
                f.write(f"{k + 1} {btype[k]} {a + 1} {b + 1}\n")
