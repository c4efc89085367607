"""The packing generator (issue 3)."""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hfrac.packing import disc_count, pack


def test_paper_density_and_reproducibility():
    net = pack(50, 100, seed=3)
    # N = area / (pi E[r^2]) with r uniform in [1/3, 2/3]: 5000 / (7 pi / 27) = 6139 (paper: 6,143)
    assert disc_count(5000, 1 / 3, 2 / 3) == 6139
    assert abs(net.n - 6139) <= 20    # discs left in no triangle by the boundary trimming
    assert net.radius.min() >= 1 / 3 and net.radius.max() <= 2 / 3
    assert abs(net.radius.mean() - 0.5) < 4 * (1 / 3) / math.sqrt(12 * net.n)
    again = pack(50, 100, seed=3)
    np.testing.assert_array_equal(net.xy, again.xy)
    np.testing.assert_array_equal(net.bonds, again.bonds)
    assert not np.array_equal(pack(50, 100, seed=4).xy[:10], net.xy[:10])


def test_bonds_are_the_triangle_edges_and_each_has_one_or_two_triangles():
    net = pack(20, 30, seed=1)
    tri = net.triangles
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), axis=1)
    edges, count = np.unique(e, axis=0, return_counts=True)
    np.testing.assert_array_equal(edges, net.bonds)
    assert set(count) <= {1, 2}
    # mean coordination of a triangulation, close to 6 in the bulk
    assert 5.5 < 2 * len(net.bonds) / net.n < 6.0
    # the centres are spread like a jammed packing: no two closer than a third of a mean diameter
    d, _ = cKDTree(net.xy).query(net.xy, k=2)
    assert d[:, 1].min() > 0.33


def test_holes_are_empty_and_not_bridged():
    holes = [("circle", 15.0, 15.0, 3.0), ("rect", 2.0, 2.0, 6.0, 4.0)]
    net = pack(30, 30, seed=2, holes=holes)
    r = np.hypot(net.xy[:, 0] - 15, net.xy[:, 1] - 15)
    assert (r >= 3.0).all()
    centroid = net.xy[net.triangles].mean(1)
    assert (np.hypot(centroid[:, 0] - 15, centroid[:, 1] - 15) >= 3.0).all()
    assert not ((net.xy[:, 0] > 2) & (net.xy[:, 0] < 6) & (net.xy[:, 1] > 2) & (net.xy[:, 1] < 4)).any()


def test_bad_arguments():
    with pytest.raises(ValueError, match="r_min"):
        pack(10, 10, r_min=0.5, r_max=0.4)
    with pytest.raises(ValueError, match="unknown hole shape"):
        pack(10, 10, holes=[("square", 1, 1, 2)])


@pytest.mark.parametrize("holes, message", [
    ([("circle", 5.0, 5.0, -1.0)], "circle hole radius must be > 0"),
    ([("rect", 6.0, 2.0, 2.0, 4.0)], "rect hole needs X0 < X1"),
    ([("circle", math.nan, 5.0, 1.0)], "not finite"),
    ([("circle", 5.0, 5.0, math.inf)], "not finite"),
    ([("circle", 5.0, 5.0, 20.0)], "leave no room for discs"),
])
def test_bad_holes(holes, message):
    with pytest.raises(ValueError, match=message):
        pack(10, 10, holes=holes)


@pytest.mark.parametrize("args, message", [
    (["--width", "nan"], "width must be finite"),
    (["--height", "inf"], "height must be finite"),
    (["--circle", "5", "5", "-2"], "circle hole radius must be > 0"),
    (["--rect", "8", "2", "2", "4"], "rect hole needs X0 < X1"),
    (["--circle", "5", "5", "50"], "leave no room for discs"),
])
def test_bad_command_line_is_one_line_not_a_traceback(args, message, tmp_path):
    import subprocess
    import sys
    from conftest import TOP, clean_env
    env = dict(clean_env(), PYTHONPATH=f"{TOP}/python")
    p = subprocess.run([sys.executable, "-m", "hfrac.packing", "--width", "10", "--height", "10",
                        *args, "--out", str(tmp_path / "x.data")], capture_output=True, text=True,
                       env=env)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert message in p.stderr.strip().splitlines()[-1]


def test_holes_over_the_edge_or_each_other_keep_the_density():
    # a half-disc cut at the left edge, and a slot across a wellbore: the area outside the holes,
    # not the sum of their areas (which counts 39 and 2 units of area too many)
    for holes, outside in [([("circle", 0.0, 15.0, 5.0)], 900 - math.pi * 25 / 2),
                           ([("circle", 15.0, 15.0, 2.0), ("rect", 14.5, 11.0, 15.5, 19.0)],
                            900 - math.pi * 4 - 2 * 2.03)]:
        net = pack(30, 30, seed=2, holes=holes)
        expected = disc_count(outside, 1 / 3, 2 / 3)
        assert expected - 6 <= net.n <= expected    # a few dropped by the boundary trimming
