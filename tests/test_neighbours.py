import numpy as np

from dempoly.neighbours import NeighbourList, point_polygon_distance


def _pairs(c):
    return set(zip(c.i.tolist(), c.j.tolist(), strict=True)), set(
        zip(c.wall_i.tolist(), c.wall.tolist(), strict=True)
    )


def test_kdtree_equals_brute_force_and_is_sorted():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 0.02, (400, 2))
    radius = rng.uniform(0.3e-3, 0.8e-3, 400)
    fixed = np.zeros(400, bool)
    fixed[:20] = True
    wall = np.array([[0.0, -1e-3], [0.02, -1e-3], [0.02, 0.0], [0.0, 0.0]])
    kd = NeighbourList(radius, fixed, [wall], skin=1e-4).candidates(pos)
    bf = NeighbourList(radius, fixed, [wall], skin=1e-4, method="brute").candidates(pos)
    assert _pairs(kd) == _pairs(bf)
    assert len(kd.i) > 100
    keys = kd.i * 1000 + kd.j
    assert np.all(np.diff(keys) > 0)
    # the exact criterion, from scratch
    d = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
    want = {(a, b) for a in range(400) for b in range(a + 1, 400)
            if d[a, b] < radius[a] + radius[b] + 1e-4 and not (fixed[a] and fixed[b])}  # fmt: skip
    assert _pairs(kd)[0] == want
    assert all(not fixed[i] for i in kd.wall_i)


def test_rebuild_only_when_skin_used_up():
    pos = np.array([[0.0, 0.0], [3.0, 0.0]])
    nl = NeighbourList(np.ones(2), np.zeros(2, bool), [], skin=0.4)
    nl.candidates(pos)
    nl.candidates(pos + [[0.19, 0.0], [0.0, 0.0]])
    assert nl.builds == 1
    c = nl.candidates(pos + [[0.21, 0.0], [0.0, 0.0]])
    assert nl.builds == 2 and len(c.i) == 0


def test_point_polygon_distance():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    d = point_polygon_distance(np.array([[0.5, 0.5], [2.0, 0.5], [2.0, 2.0]]), square)
    np.testing.assert_allclose(d, [0.0, 1.0, np.sqrt(2.0)])
