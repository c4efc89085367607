"""What users do around a hydraulic fracturing run: read its outputs (the data file, fix
hfrac/relax's break log, fix hfrac/flow's pore and throat dumps, a fix print file), measure the
fracture pattern, and draw and export it.

The fracture is the set of broken throats: each joins the pressure nodes (circumcentres) of
the two pores on either side of a broken beam, so the crack runs along the dual lattice, as
in Fig. 2 of the paper. Its graph (networkx) has the pores as nodes and the broken throats as
edges; a throat into a rate boundary (the wellbore) ends at the node "well". Positions are
the reference (stress-free) ones, which the dumps use; the displacements are of the order of
the strain (1e-3) and do not show in a picture.

Measures (`pattern`):
  broken beams, total fracture length (sum of the broken throats' node-to-node lengths),
  tips (pores of degree 1), branch points (degree >= 3), branches (chains between tips,
  branch points and the well), arms (branches crossing the circle at half the pattern's radius
  R, the largest distance of a broken beam from the well), box-counting dimension of the broken
  beams' midpoints (boxes from 2 bond lengths to R/2, least squares in log-log), stimulated
  area (convex hull of the broken beams' midpoints), maximum aperture and the mean aperture in
  rings of distance from the well. The same counts for the fracture the well feeds (the graph's
  component that holds the node "well"): `fed_throats`, `fed_tips`, `fed_branch_points`; they
  leave out the microcracks beside and ahead of it, which count as tips of their own.

Comparison (`against`): a run's differences from a reference run of the same scene (the break
sequence, the wellbore pressure, the length and the largest aperture), for error against run
time (examples/vertical_well/README.md).
"""
import json
import math
import os
import shutil
import subprocess
import warnings

import numpy as np


def read_data(path):
    """A LAMMPS data file of discs (atom_style bpm/sphere): positions xy[tag] (tags index rows,
    row 0 unused), radii r[tag] and the bonds (tag1, tag2) as arrays."""
    with open(path) as f:
        text = f.read()
    atoms = text.split("Atoms")[1].split("Bonds")[0] if "Bonds" in text else text.split("Atoms")[1]
    rows = np.array([[float(v) for v in line.split()[:7]] for line in atoms.splitlines()[1:]
                     if line.strip() and not line.lstrip().startswith("#")])
    n = int(rows[:, 0].max()) + 1
    xy = np.zeros((n, 2))
    r = np.zeros(n)
    xy[rows[:, 0].astype(int)] = rows[:, 5:7]
    r[rows[:, 0].astype(int)] = 0.5 * rows[:, 3]
    bonds = np.zeros((0, 2), dtype=int)
    if "Bonds" in text:
        b = [line.split() for line in text.split("Bonds")[1].splitlines()[1:] if line.strip()]
        bonds = np.array([[int(v[2]), int(v[3])] for v in b if len(v) >= 4], dtype=int)
    return xy, r, bonds


def read_breaks(path):
    """fix hfrac/relax's log: one row per broken beam (step, tag1, tag2, tau, x, y, strain, phi,
    total); none before the first break."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "loadtxt: input contained no data")
        a = np.loadtxt(path, comments="#", ndmin=2)
    return a.reshape(-1, 9)


def read_steps(path):
    """Rows of a fix print file, one per step: the last row written at each time (fix print
    also writes at the setup of each run)."""
    rev = np.atleast_2d(np.loadtxt(path, comments="#"))[::-1]
    _, keep = np.unique(rev[:, 0], return_index=True)    # sorted by time
    return rev[keep]


def against(run, ref):
    """A run's differences from a reference run of the same scene (the directories of their
    breaks.txt, steps.txt and result.json): whether the same beams broke in the same order, the
    first break that differs (1-based; None), the largest difference of the wellbore pressure
    over the times both reached (the run's pressure interpolated linearly to the reference's
    step times, so that runs of another time step compare at the same times), relative to the
    reference's largest, and the relative differences of the fracture length and the largest
    aperture at the end."""
    a, b = read_breaks(os.path.join(run, "breaks.txt")), read_breaks(os.path.join(ref, "breaks.txt"))
    pairs_a = [tuple(r) for r in a[:, 1:3].astype(int)]
    pairs_b = [tuple(r) for r in b[:, 1:3].astype(int)]
    n = min(len(pairs_a), len(pairs_b))
    first = next((i + 1 for i in range(n) if pairs_a[i] != pairs_b[i]), None)
    if first is None and len(pairs_a) != len(pairs_b):
        first = n + 1
    sa, sb = read_steps(os.path.join(run, "steps.txt")), read_steps(os.path.join(ref, "steps.txt"))
    # until this compared row by row, a run at another time step was compared at other times
    tb = sb[(sb[:, 0] >= sa[0, 0]) & (sb[:, 0] <= sa[-1, 0])]
    pa = np.interp(tb[:, 0], sa[:, 0], sa[:, 1])    # exact at the run's own step times
    dp = float(np.max(np.abs(pa - tb[:, 1])) / max(np.max(np.abs(tb[:, 1])), 1e-300))
    with open(os.path.join(run, "result.json")) as f:
        ra = json.load(f)["pattern"]
    with open(os.path.join(ref, "result.json")) as f:
        rb = json.load(f)["pattern"]
    rel = lambda k: abs(ra[k] - rb[k]) / max(abs(rb[k]), 1e-300)    # noqa: E731
    return {"same_breaks": first is None, "first_different_break": first,
            "wellbore_pressure": dp, "length": rel("length"), "max_aperture": rel("max_aperture")}


class Frame:
    """One dump of fix hfrac/flow: pores (x, y, p, area; the pores only: a throat's node past
    the last pore is a rate boundary's) and throats (tag1, tag2, node1, node2, broken, aperture,
    conductance)."""

    def __init__(self, prefix, step):
        self.step = step
        P = np.loadtxt(f"{prefix}.{step}.pores", comments="#", ndmin=2)
        self.pores = P
        self.throats = np.loadtxt(f"{prefix}.{step}.throats", comments="#", ndmin=2)
        self.time = frame_time(prefix, step)

    def broken(self):
        return self.throats[self.throats[:, 4] == 1]


def frame_time(prefix, step):
    """The time of a dump, from its header line (nan if it has none)."""
    with open(f"{prefix}.{step}.throats") as f:
        head = f.readline().split()
    return float(head[head.index("time") + 1]) if "time" in head else float("nan")


def frames(prefix):
    """The steps of the dumps written under this prefix, in order."""
    d, base = os.path.split(prefix)
    steps = []
    if not os.path.isdir(d or "."):
        return steps
    for f in os.listdir(d or "."):
        if f.startswith(base + ".") and f.endswith(".throats"):
            steps.append(int(f[len(base) + 1:-len(".throats")]))
    return sorted(steps)


def fracture_graph(frame, well=(0.0, 0.0)):
    """networkx Graph of the broken throats of a frame: nodes are pore indices (x, y, p) and
    "well" for a rate boundary's node (at well, its pressure not in the dump: nan); edges carry
    the aperture, the node-to-node length and the beam's atom IDs."""
    import networkx as nx
    P = frame.pores
    g = nx.Graph()
    npores = len(P)
    for row in frame.broken():
        a, b = int(row[2]), int(row[3])
        if b < 0:
            continue    # a throat to the closed outside or a pressure boundary
        na = a if a < npores else "well"
        nb = b if b < npores else "well"
        pa = P[a, :2] if a < npores else np.asarray(well, dtype=float)
        pb = P[b, :2] if b < npores else np.asarray(well, dtype=float)
        for n, pos, k in ((na, pa, a), (nb, pb, b)):
            if n not in g:    # the dump has no row for a rate boundary's node
                g.add_node(n, x=float(pos[0]), y=float(pos[1]),
                           p=float(P[k, 2]) if k < npores else float("nan"))
        g.add_edge(na, nb, aperture=float(row[5]), length=float(np.hypot(*(pa - pb))),
                   tags=(int(row[0]), int(row[1])))
    return g


def branches(g):
    """Chains of the graph between nodes whose degree is not 2 (and the well): list of lists
    of edges."""
    special = {n for n in g if g.degree(n) != 2 or n == "well"}
    seen, out = set(), []
    for s in special:
        for nb in g.neighbors(s):
            e = frozenset((s, nb))
            if e in seen:
                continue
            chain, prev, cur = [(s, nb)], s, nb
            seen.add(e)
            while cur not in special:
                nxt = [n for n in g.neighbors(cur) if n != prev][0]
                e = frozenset((cur, nxt))
                if e in seen:
                    break
                seen.add(e)
                chain.append((cur, nxt))
                prev, cur = cur, nxt
            out.append(chain)
    # closed loops of degree-2 nodes only are one branch each
    for e in g.edges():
        if frozenset(e) not in seen:
            seen.add(frozenset(e))
            out.append([e])
    return out


def box_dimension(pts, smin, smax, nsizes=8):
    """Box-counting dimension of a point set: boxes of sides from smin to smax (geometric), the
    slope of log N against log 1/s by least squares. Returns (D, sizes, counts)."""
    if len(pts) < 2 or not smax > smin:
        return float("nan"), [], []
    sizes = np.geomspace(smin, smax, nsizes)
    counts = []
    lo = pts.min(axis=0)
    for s in sizes:
        counts.append(len({tuple(c) for c in np.floor((pts - lo) / s).astype(int)}))
    D = -np.polyfit(np.log(sizes), np.log(counts), 1)[0]
    return float(D), sizes.tolist(), counts


def pattern(frame, breaks, centre, nrings=8):
    """The measures of the module docstring at a frame, with the broken beams of the break log
    up to its step; centre is the well's (x, y)."""
    from scipy.spatial import ConvexHull
    c = np.asarray(centre, dtype=float)
    br = breaks[breaks[:, 0] <= frame.step] if len(breaks) else breaks
    mid = br[:, 4:6] if len(br) else np.zeros((0, 2))
    dist = np.hypot(*(mid - c).T) if len(mid) else np.zeros(0)
    R = float(dist.max()) if len(dist) else 0.0
    g = fracture_graph(frame, well=c)
    deg = dict(g.degree())
    tips = [n for n, d in deg.items() if d == 1 and n != "well"]
    bpoints = [n for n, d in deg.items() if d >= 3 and n != "well"]
    chains = branches(g)
    import networkx as nx
    fed = nx.node_connected_component(g, "well") if "well" in g else set()

    def rad(n):
        return math.hypot(g.nodes[n]["x"] - c[0], g.nodes[n]["y"] - c[1])

    arms = sum(1 for a, b in g.edges() if (rad(a) - 0.5 * R) * (rad(b) - 0.5 * R) < 0)
    D, sizes, counts = box_dimension(mid, 2.0, 0.5 * R) if R > 8.0 else (float("nan"), [], [])
    area = float(ConvexHull(mid).volume) if len(mid) >= 3 else 0.0
    ap = np.array([g.edges[e]["aperture"] for e in g.edges()]) if g.number_of_edges() else np.zeros(0)
    er = np.array([0.5 * (rad(a) + rad(b)) for a, b in g.edges()]) if g.number_of_edges() else np.zeros(0)
    rings = []
    if len(er):
        edges_r = np.linspace(0.0, max(er.max(), 1e-9), nrings + 1)
        for lo, hi in zip(edges_r[:-1], edges_r[1:]):
            k = (er >= lo) & (er <= hi)
            if k.any():
                rings.append({"r": float(0.5 * (lo + hi)), "aperture": float(ap[k].mean()),
                              "throats": int(k.sum())})
    return {"step": int(frame.step), "time": frame.time, "broken": int(len(br)),
            "radius": R, "length": float(sum(g.edges[e]["length"] for e in g.edges())),
            "tips": len(tips), "branch_points": len(bpoints), "branches": len(chains),
            "fed_throats": int(g.subgraph(fed).number_of_edges()),
            "fed_tips": sum(1 for n in tips if n in fed),
            "fed_branch_points": sum(1 for n in bpoints if n in fed),
            "arms_at_half_radius": int(arms),
            "box_dimension": D, "box_sizes": sizes, "box_counts": counts,
            "stimulated_area": area,
            "max_aperture": float(ap.max()) if len(ap) else 0.0,
            "aperture_by_distance": rings}


def efficiency(steps, store=0.0, p0=0.0):
    """Per step from the columns of a scene's steps.txt (time, wellbore pressure, injected,
    matrix and wellbore storage, fracture storage, ...): the volumes in fractures, leaked off
    into the matrix (the matrix storage less the wellbore's own, store (p - p0)) and the fluid
    efficiency (fracture / injected)."""
    t, pw, inj, mat, frac = steps[:, 0], steps[:, 1], steps[:, 2], steps[:, 3], steps[:, 4]
    leak = mat - store * (pw - p0)
    eff = np.where(inj > 0, frac / np.where(inj > 0, inj, 1.0), 0.0)
    return {"time": t.tolist(), "injected": inj.tolist(), "fracture": frac.tolist(),
            "leaked": leak.tolist(), "wellbore": (store * (pw - p0)).tolist(),
            "efficiency": eff.tolist()}


def pressures(steps):
    """Breakdown pressure (the wellbore pressure at the step before the first broken beam's
    step ends, the peak of the loading) and propagation pressure (the median over the second
    half of the steps that broke beams); nan without a broken beam (the largest pressure
    reached is then no breakdown)."""
    t, pw = steps[:, 0], steps[:, 1]
    nb = steps[:, 5]
    if not (nb > 0).any():
        return {"breakdown": float("nan"), "t_breakdown": float("nan"),
                "propagation": float("nan"), "max": float(pw.max())}
    first = int(np.argmax(nb > 0))
    breakdown = float(pw[:first + 1].max())
    growing = np.where(np.diff(np.concatenate([[0], nb])) > 0)[0]
    late = growing[len(growing) // 2:]
    prop = float(np.median(pw[late])) if len(late) else float("nan")
    return {"breakdown": breakdown, "t_breakdown": float(t[first]), "propagation": prop,
            "max": float(pw.max())}


def draw(frame, xy, ax, colour="aperture", cmap="viridis", lw=1.6):
    """Draw the broken throats of a frame on a matplotlib axis, coloured by aperture or by the
    mean pressure of their two nodes; returns the LineCollection (for a colour bar)."""
    from matplotlib.collections import LineCollection
    P = frame.pores
    br = frame.broken()
    br = br[(br[:, 3] >= 0) & (br[:, 2] < len(P)) & (br[:, 3] < len(P))]
    a, b = br[:, 2].astype(int), br[:, 3].astype(int)
    segs = np.stack([P[a, :2], P[b, :2]], axis=1)
    if colour == "aperture":
        val = br[:, 5]
    else:
        val = 0.5 * (P[a, 2] + P[b, 2])
    lc = LineCollection(segs, array=val, cmap=cmap, linewidths=lw)
    ax.add_collection(lc)
    return lc


def write_vtk(path_stem, frame, xy, r, bonds):
    """VTK (.vtu, meshio) files that ParaView opens: STEM_discs.vtu (discs as vertices with
    their radius, intact beams as lines) and STEM_fractures.vtu (pore nodes with their pressure,
    broken throats as lines with their aperture). Returns the two paths."""
    import meshio
    ids = np.arange(len(xy))[r > 0]
    index = -np.ones(len(xy), dtype=int)
    index[ids] = np.arange(len(ids))
    broken = {(int(t[0]), int(t[1])) for t in frame.broken()}
    intact = np.array([b for b in bonds if (min(b), max(b)) not in broken], dtype=int).reshape(-1, 2)
    pts = np.column_stack([xy[ids], np.zeros(len(ids))])
    m = meshio.Mesh(pts, [("vertex", np.arange(len(ids)).reshape(-1, 1)),
                          ("line", index[intact])],
                    point_data={"radius": r[ids]})
    p1 = f"{path_stem}_discs.vtu"
    meshio.write(p1, m)
    P = frame.pores
    br = frame.broken()
    br = br[(br[:, 3] >= 0) & (br[:, 3] < len(P))]
    ppts = np.column_stack([P[:, :2], np.zeros(len(P))])
    m2 = meshio.Mesh(ppts, [("line", br[:, 2:4].astype(int))], point_data={"pressure": P[:, 2]},
                     cell_data={"aperture": [br[:, 5]]})
    p2 = f"{path_stem}_fractures.vtu"
    meshio.write(p2, m2)
    return p1, p2


def movie(pngs, path, fps=6):
    """An mp4 of an image sequence with ffmpeg (`./hfrac setup movies` installs it); returns the
    path, or None with no ffmpeg."""
    exe = shutil.which("ffmpeg")
    if not exe or not pngs:
        return None
    d = os.path.dirname(os.path.abspath(pngs[0]))
    listing = os.path.join(d, "frames.txt")
    with open(listing, "w") as f:
        for p in pngs:
            f.write(f"file '{os.path.abspath(p)}'\nduration {1.0 / fps}\n")
    subprocess.run([exe, "-y", "-loglevel", "error", "-f", "concat", "-safe", "0", "-i", listing,
                    "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", path],
                   check=True)
    os.remove(listing)
    return path


def export(out, pngs, last, xy, r, bonds, make_movie=False):
    """The end of a scene's pictures: OUT/growth.mp4 of the frames' pngs (with make_movie and
    ffmpeg) and OUT/vtk/stepN_{discs,fractures}.vtu of the last frame."""
    if make_movie:
        movie(pngs, os.path.join(out, "growth.mp4"))
    os.makedirs(os.path.join(out, "vtk"), exist_ok=True)
    return write_vtk(os.path.join(out, "vtk", f"step{last.step}"), last, xy, r, bonds)
