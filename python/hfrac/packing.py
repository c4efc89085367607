"""Random disc packings for HFRAC, as in section 3 of Huang, Mattson and Podgornay.

Radii are uniform in [r_min, r_max] (default 1/3 and 2/3: mean 0.5, ratio 2). The number of discs
is the paper's density: N = solid area / (pi E[r^2]), which gives 6,143 (here 6,139) discs in
50 x 100; they cover the area once, more than a random close packing can, so discs overlap.

Placement: random centres, then soft-disc overlap removal with the radii scaled so that the
scaled discs fill `jam` (0.80) of the area; this spreads the centres like a jammed packing.
Bonds are the edges of the Delaunay triangulation of the centres (not "touching pairs", which in
an overlapping packing are ill defined and leave non-triangular pores): every pore of the
flow lattice is then a triangle and every bond has one throat. Triangles whose centroid lies in a
hole are removed, and thin triangles along the outer and hole boundaries are trimmed while their
boundary edge is longer than `trim` times the sum of the two radii.

Command line: python3 -m hfrac.packing --width 50 --height 100 --seed 1 --out sample.data
"""
import argparse
import math
import time

import numpy as np
from scipy.spatial import Delaunay, cKDTree

from .network import Network, write_data


def disc_count(area, r_min, r_max):
    er2 = (r_max ** 3 - r_min ** 3) / (3.0 * (r_max - r_min)) if r_max > r_min else r_min ** 2
    return int(round(area / (math.pi * er2)))


def in_holes(xy, holes):
    """Mask of points inside any hole: ('circle', cx, cy, r) or ('rect', x0, y0, x1, y1)."""
    m = np.zeros(len(xy), dtype=bool)
    for h in holes:
        if h[0] == "circle":
            m |= (xy[:, 0] - h[1]) ** 2 + (xy[:, 1] - h[2]) ** 2 < h[3] ** 2
        elif h[0] == "rect":
            m |= (xy[:, 0] > h[1]) & (xy[:, 0] < h[3]) & (xy[:, 1] > h[2]) & (xy[:, 1] < h[4])
        else:
            raise ValueError(f"unknown hole shape {h[0]!r}: use 'circle' or 'rect'")
    return m


def check_holes(holes):
    """ValueError with a one-line message for a hole that is malformed, not finite, empty or
    inverted."""
    for h in holes:
        if h[0] not in ("circle", "rect") or len(h) != (4 if h[0] == "circle" else 5):
            raise ValueError(f"unknown hole shape {h!r}: use ('circle', cx, cy, r) or "
                             "('rect', x0, y0, x1, y1)")
        if not all(math.isfinite(v) for v in h[1:]):
            raise ValueError(f"hole {h!r} has a value that is not finite")
        if h[0] == "circle" and not h[3] > 0:
            raise ValueError(f"circle hole radius must be > 0, not {h[3]}")
        if h[0] == "rect" and not (h[3] > h[1] and h[4] > h[2]):
            raise ValueError(f"rect hole needs X0 < X1 and Y0 < Y1, not {h[1:]}")


def hole_area(holes):
    check_holes(holes)
    a = 0.0
    for h in holes:
        a += math.pi * h[3] ** 2 if h[0] == "circle" else (h[3] - h[1]) * (h[4] - h[2])
    return a


def pack(width=50.0, height=100.0, r_min=1.0 / 3.0, r_max=2.0 / 3.0, seed=1, holes=(),
         origin=(0.0, 0.0), jam=0.80, iterations=80, trim=1.5, n=None):
    """Random packing in the rectangle [origin, origin + (width, height)] minus holes.
    Returns a Network with bonds (Delaunay edges) and triangles (0-based indices)."""
    for name, v in (("width", width), ("height", height), ("r_min", r_min), ("r_max", r_max),
                    ("jam", jam), ("trim", trim)) + tuple(zip(("origin x", "origin y"), origin)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, not {v}")
    if not (0 < r_min <= r_max):
        raise ValueError("need 0 < r_min <= r_max")
    if width <= 2 * r_max or height <= 2 * r_max:
        raise ValueError("the rectangle must be wider and higher than a disc")
    if not 0 < jam < 1:
        raise ValueError(f"jam must lie in (0, 1), not {jam}")
    rng = np.random.default_rng(seed)
    holes = list(holes)
    area = width * height - hole_area(holes)
    if holes:
        # the area outside the holes, sampled: holes may overlap each other or the edge, where
        # the sum of their areas is wrong
        probe = np.random.default_rng(0).uniform((0, 0), (width, height), (200000, 2))
        sampled = (1.0 - in_holes(probe + np.asarray(origin), holes).mean()) * width * height
        if sampled < 4 * math.pi * r_max ** 2:
            raise ValueError("the holes leave no room for discs in the rectangle")
        frac = sampled / (width * height)
        if abs(sampled - area) > 5 * math.sqrt(frac * (1 - frac) / len(probe)) * width * height:
            area = sampled    # differs by more than the sampling error
    if n is None:
        n = disc_count(area, r_min, r_max)
    # draw more centres in the full rectangle, drop those in holes, keep n
    ntot = int(math.ceil(n * width * height / area)) + 16
    xy = rng.uniform((0, 0), (width, height), (ntot, 2))
    xy = xy[~in_holes(xy + origin, holes)][:n]
    n = len(xy)
    radius = rng.uniform(r_min, r_max, n)
    scale = math.sqrt(jam * area / (math.pi * np.sum(radius ** 2)))
    rs = scale * radius
    lo, hi = rs[:, None], np.array([width, height]) - rs[:, None]
    for _ in range(iterations):
        pairs = cKDTree(xy).query_pairs(2.0 * rs.max(), output_type="ndarray")
        if len(pairs) == 0:
            break
        d = xy[pairs[:, 1]] - xy[pairs[:, 0]]
        dist = np.sqrt((d ** 2).sum(1))
        overlap = rs[pairs[:, 0]] + rs[pairs[:, 1]] - dist
        keep = overlap > 0
        if not keep.any():
            break
        p, d, dist, overlap = pairs[keep], d[keep], dist[keep], overlap[keep]
        push = (0.5 * overlap / np.maximum(dist, 1e-12))[:, None] * d
        move = np.zeros_like(xy)
        np.add.at(move, p[:, 0], -push)
        np.add.at(move, p[:, 1], push)
        xy = np.clip(xy + 0.5 * move, lo, hi)
        # push discs out of holes again
        inside = in_holes(xy + origin, holes)
        if inside.any():
            xy[inside] = rng.uniform((0, 0), (width, height), (inside.sum(), 2))
    xy = xy + np.asarray(origin)
    tri = Delaunay(xy).simplices
    if holes:
        tri = tri[~in_holes(xy[tri].mean(1), holes)]
    tri = trim_boundary(xy, radius, tri, trim)
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), axis=1)
    bonds = np.unique(edges, axis=0)
    # discs in no triangle (isolated by trimming) are dropped
    used = np.zeros(n, dtype=bool)
    used[tri.ravel()] = True
    if not used.all():
        new = -np.ones(n, dtype=int)
        new[used] = np.arange(used.sum())
        xy, radius, tri, bonds = xy[used], radius[used], new[tri], new[bonds]
    box = (origin[0] - r_max, origin[0] + width + r_max, origin[1] - r_max, origin[1] + height + r_max)
    return Network(xy, radius, bonds, box, (False, False), tri)


def trim_boundary(xy, radius, tri, trim):
    """Remove boundary triangles whose boundary edge is longer than trim * (r_i + r_j)."""
    while True:
        e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), axis=1)
        owner = np.tile(np.arange(len(tri)), 3)
        _, inv, count = np.unique(e, axis=0, return_inverse=True, return_counts=True)
        boundary = count[inv.ravel()] == 1
        length = np.linalg.norm(xy[e[:, 0]] - xy[e[:, 1]], axis=1)
        bad = boundary & (length > trim * (radius[e[:, 0]] + radius[e[:, 1]]))
        if not bad.any():
            return tri
        tri = np.delete(tri, np.unique(owner[bad]), axis=0)


def write_triangles(path, net):
    """Pores of the flow lattice: one triangle of atom IDs (index + 1) a line."""
    np.savetxt(path, net.triangles + 1, fmt="%d", header="HFRAC pores: atom IDs of each triangle")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", type=float, default=50.0)
    ap.add_argument("--height", type=float, default=100.0)
    ap.add_argument("--rmin", type=float, default=1.0 / 3.0)
    ap.add_argument("--rmax", type=float, default=2.0 / 3.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--circle", type=float, nargs=3, action="append", default=[],
                    metavar=("CX", "CY", "R"), help="circular hole (repeatable)")
    ap.add_argument("--rect", type=float, nargs=4, action="append", default=[],
                    metavar=("X0", "Y0", "X1", "Y1"), help="rectangular hole (repeatable)")
    ap.add_argument("--out", required=True, help="LAMMPS data file; triangles go to OUT.triangles")
    a = ap.parse_args(argv)
    holes = [("circle", *c) for c in a.circle] + [("rect", *r) for r in a.rect]
    t = time.perf_counter()
    try:
        net = pack(a.width, a.height, a.rmin, a.rmax, a.seed, holes)
    except ValueError as e:
        ap.error(str(e))
    write_data(a.out, net)
    write_triangles(a.out + ".triangles", net)
    print(f"{net.n} discs, {len(net.bonds)} bonds, {len(net.triangles)} triangles "
          f"in {time.perf_counter() - t:.2f} s -> {a.out}")


if __name__ == "__main__":
    main()
