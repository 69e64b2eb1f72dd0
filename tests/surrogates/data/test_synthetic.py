import numpy as np
import pytest

from surrogates.data.geometry import Grid, HullGeometry, voxelise_hull
from surrogates.data.slices import axis_slices
from surrogates.data.ranges import condition_grid
from surrogates.data.sampling import synthesize
from surrogates.data.synthetic import velocity_at, reynolds_factor, WakeParameters

HULL = HullGeometry()


def test_deterministic_and_shapes():
    a = synthesize(2.0, 20.0, 32)
    b = synthesize(2.0, 20.0, 32)
    assert np.array_equal(a.velocity, b.velocity)
    assert a.velocity.shape == (32, 32, 32) and a.velocity.dtype == np.float32
    assert a.voxel_m == pytest.approx(155 / 32)


@pytest.mark.parametrize("R", [32, 64, 128])
def test_hull_mask_and_goal(R):
    g = Grid(R)
    solid = voxelise_hull(g, HULL)
    assert solid.any()
    assert np.array_equal(solid, solid[:, ::-1, :]), "hull mask must be port/starboard symmetric"
    f = synthesize(1.0, 0.0, R)
    i, j, k = f.goal_index
    assert not f.solid[i, j, k]
    # the goal sits at the bay, under the hull, about 7 m aft of the bow
    x = g.centres(0)[i]
    assert abs(x - (HULL.bow_x + 7.0)) <= g.voxel_m
    assert f.solid[:, j - 1 : j + 1, k:].any()
    assert np.all(f.velocity[f.solid] == 0)


def test_freestream_far_from_hull():
    v = velocity_at(np.array([[-70.0, 60.0, 60.0]]), 3.0, 0.0)
    assert v[0] == pytest.approx(3.0, rel=1e-3)


def test_bow_stagnation_and_side_speedup():
    v = velocity_at(np.array([[HULL.bow_x - 0.3, 0, 0], [0.0, 2.2, 0.0]]), 2.0, 0.0)
    assert v[0] < 0.7 * 2.0  # slowed ahead of the bow
    assert v[1] > 2.0  # potential-flow speed-up beside the hull


def test_wake_deficit_recovers_downstream():
    pts = np.array([[HULL.stern_x + k * HULL.length, 0.0, 0.0] for k in (1, 3, 6)])
    deficit = 1 - velocity_at(pts, 2.0, 0.0) / 2.0
    assert deficit[0] > deficit[1] > deficit[2] > 0
    # the wake spreads: the half-deficit radius grows from 3 to 6 hull lengths (nearer the stern
    # the propeller race fills the centre and flattens the profile)
    ys = np.linspace(0, 15, 301)
    half = []
    for k in (3, 6):
        pts = np.stack([np.full_like(ys, HULL.stern_x + k * HULL.length), ys, 0 * ys], 1)
        d = 1 - velocity_at(pts, 2.0, 0.0) / 2.0
        half.append(ys[np.argmax(d < 0.5 * d[0])])
    assert half[1] > half[0] > 1.0


def test_wake_deflected_along_inflow():
    th = np.deg2rad(40)
    d = np.array([np.cos(th), np.sin(th), 0.0])
    stern = np.array([HULL.stern_x, 0, 0])
    on_axis = velocity_at((stern + 22 * d)[None], 2.0, 40.0)[0]
    hull_axis = velocity_at(np.array([[HULL.stern_x + 22, 0, 0]]), 2.0, 40.0)[0]
    assert on_axis < 0.9 * 2.0 and hull_axis > 0.99 * 2.0


def test_crossflow_vortices_grow_with_angle():
    # port/starboard asymmetry of the horizontal slice grows with heading angle
    asym = []
    for ang in (0.0, 20.0, 40.0):
        h, _ = axis_slices(synthesize(2.0, ang, 64).velocity / 2.0)
        asym.append(float(np.abs(h - h[:, ::-1]).mean()))
    assert asym[0] < 1e-6 < asym[1] < asym[2]


def test_weak_reynolds_dependence():
    p = WakeParameters()
    lo, hi = reynolds_factor(0.1, HULL, p), reynolds_factor(5.0, HULL, p)
    assert 1.0 < lo < 1.6 and 0.8 < hi < 1.0
    a = synthesize(0.5, 10.0, 32).velocity / 0.5
    b = synthesize(4.5, 10.0, 32).velocity / 4.5
    diff = np.abs(a - b).max()
    assert 1e-4 < diff < 0.1


@pytest.mark.parametrize(
    "speed,angle,key",
    [(0.05, 0.0, "speed"), (6.0, 0.0, "speed"), (2.0, -5.0, "angle"), (2.0, 75.0, "angle"), (float("nan"), 0, "speed")],
)
def test_out_of_range_condition(speed, angle, key):
    with pytest.raises(ValueError, match=f"{key}: expected"):
        synthesize(speed, angle, 32)


def test_condition_grid_default_is_paper_550():
    s, a = condition_grid()
    assert len(s) == 550 and s.min() == pytest.approx(0.1) and s.max() == pytest.approx(5.0)
    assert sorted(set(a.tolist())) == list(range(0, 55, 5))
    with pytest.raises(ValueError, match="--speeds"):
        condition_grid("1:x:1")
    s, a = condition_grid("1.5,4.5", "0,45")
    assert sorted(zip(s.tolist(), a.tolist())) == [(1.5, 0.0), (1.5, 45.0), (4.5, 0.0), (4.5, 45.0)]
    with pytest.raises(ValueError, match="--angles: expected a comma list"):
        condition_grid("1.5", "0,x")


def test_voxels_hold_cell_averages_of_the_velocity_vector():
    from surrogates.data.synthetic import flow_components, reynolds_factor

    p = WakeParameters()
    g = Grid(64)
    f = synthesize(2.0, 30.0, 64)
    # two per axis at 64^3 (2.42 m voxels, 1.25 m spacing): the sub-points are the 128^3 centres
    h = g.voxel_m
    for idx in [(40, 34, 31), (38, 32, 32), (50, 45, 30)]:  # behind the stern, race, deflected wake
        c = np.array([g.centres(a)[i] for a, i in enumerate(idx)])
        offs = np.array([[a, b, e] for a in (-0.25, 0.25) for b in (-0.25, 0.25) for e in (-0.25, 0.25)]) * h
        assert not HULL.inside_hull(c + offs).any()
        base, deficit = flow_components(c + offs, 30.0, HULL, p)
        d = np.array([np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30)), 0])
        u = (base - reynolds_factor(2.0, HULL, p) * deficit[:, None] * d).mean(0)
        assert f.velocity[idx] == pytest.approx(2.0 * np.linalg.norm(u), rel=1e-5)
    # centre sampling is still available and differs where the race is narrower than a voxel
    pc = synthesize(2.0, 30.0, 64, params=WakeParameters(cell_sample_m=0.0))
    assert np.abs(pc.velocity - f.velocity).max() > 1e-3


def test_cell_average_keeps_coarse_and_fine_grids_consistent():
    # the mean speed over a block of the wake is nearly the same at 64^3 and 128^3
    a = synthesize(2.0, 20.0, 64).velocity
    b = synthesize(2.0, 20.0, 128).velocity
    b2 = b.reshape(64, 2, 64, 2, 64, 2).mean(axis=(1, 3, 5))
    sl = np.s_[38:60, 28:44, 26:38]  # behind the stern, around the deflected wake
    assert np.abs(a[sl] - b2[sl]).mean() < 2e-3 * 2.0


def test_a_parallel_build_writes_the_same_file_contents(tmp_path):
    from surrogates.data import load_dataset
    from surrogates.data.build import build_synthetic

    one, _ = build_synthetic(tmp_path / "one.h5", 32, "1:3:1", "0:40:20", workers=1)
    two, _ = build_synthetic(tmp_path / "two.h5", 32, "1:3:1", "0:40:20", workers=2)
    a, b = load_dataset(one), load_dataset(two)
    assert a.n_conditions == b.n_conditions == 9
    np.testing.assert_array_equal(a.speed, b.speed)
    np.testing.assert_array_equal(a.angle, b.angle)
    for i in range(a.n_conditions):
        np.testing.assert_array_equal(a.velocity[i], b.velocity[i])
    with pytest.raises(ValueError, match="workers=0"):
        build_synthetic(tmp_path / "bad.h5", 32, "1:3:1", "0:40:20", workers=0)
