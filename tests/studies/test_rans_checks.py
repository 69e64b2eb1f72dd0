"""The physics checks of the RANS study measure what they say (studies/rans_checks.py)."""

import math

import numpy as np
import pytest

from studies.drag_references import hoerner_body_cd, ittc57
from studies.rans_checks import centreline_decay, wake_shape
from surrogates.data.geometry import Grid, HullGeometry


def test_friction_line_and_hoerner_body_match_their_published_forms():
    assert ittc57(1e7) == pytest.approx(0.075 / 25.0)
    # Hoerner's streamlined body: C_D = C_f (3 l/d + 4.5 sqrt(d/l) + 21 (d/l)^2)
    cf = ittc57(4.4e7)
    assert hoerner_body_cd(4.4e7, 22.0, 2.2) == pytest.approx(cf * (30 + 4.5 * 0.1**0.5 + 0.21))


def _gaussian_wake(grid, hull, speed, deficit_at, radius_m, centre_y=0.0):
    p = grid.points()
    x = np.maximum(p[..., 0] - hull.stern_x, 1e-3)
    r2 = (p[..., 1] - centre_y) ** 2 + p[..., 2] ** 2
    d = deficit_at(x) * np.exp(-r2 / (2 * radius_m**2))
    return speed * (1 - np.where(p[..., 0] > hull.stern_x, d, 0.0))


def test_wake_shape_finds_a_known_wake():
    grid, hull = Grid(128), HullGeometry()
    v = _gaussian_wake(grid, hull, 2.0, lambda x: 0.1 + 0 * x, radius_m=4.0, centre_y=6.0)
    solid = np.zeros(v.shape, bool)
    w = wake_shape(v, solid, 2.0, grid, hull)
    assert w.deficit == pytest.approx(0.1, rel=0.05)
    # half-deficit contour of a Gaussian: r = sigma sqrt(2 ln 2)
    assert w.radius_m == pytest.approx(4.0 * math.sqrt(2 * math.log(2)), rel=0.15)
    assert w.centre_y_m == pytest.approx(6.0, abs=0.7)


def test_centreline_decay_recovers_the_exponent_of_a_power_law_wake():
    grid, hull = Grid(128), HullGeometry()
    v = _gaussian_wake(grid, hull, 2.0, lambda x: 0.5 * (x / 22.0) ** (-2 / 3), radius_m=6.0)
    out = centreline_decay(v, np.zeros(v.shape, bool), 2.0, grid, hull)
    assert out["exponent"] == pytest.approx(-2 / 3, abs=0.05)
