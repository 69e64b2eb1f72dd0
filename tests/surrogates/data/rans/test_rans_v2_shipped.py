"""The propelled, layered RANS truth shipped so far (datasets/rans_v2/, partial files of the
110-condition rebuild): every condition holds the case's promises, read off its own provenance."""

from pathlib import Path

import numpy as np
import pytest

from surrogates.data import load_dataset

ROOT = Path(__file__).resolve().parents[4]
# the partial files of the rebuild and the merged file the training reads
PARTS = sorted((ROOT / "datasets" / "rans_v2").glob("part*_128.h5")) + [ROOT / "datasets" / "rans" / "rans_128.h5"]


def test_some_of_the_rebuild_is_shipped():
    assert PARTS, "datasets/rans_v2/part*_128.h5: expected the partial files of the v2 rebuild"


@pytest.mark.parametrize("path", PARTS, ids=[p.name for p in PARTS])
def test_every_shipped_condition_is_propelled_layered_and_converged(path):
    with load_dataset(path) as ds:
        assert ds.source == "openfoam-v1912-simpleFoam-kOmegaSST-disk-swirl-layers"
        conds = ds.metadata["conditions"]
        assert len(conds) == ds.n_conditions
    for c in conds:
        where = f"{path.name}: {c['speed']:g} m/s, {c['angle']:g} deg"
        assert c["converged"] and c["swirl"] is True and c["bay_open"] is False, where
        assert abs(c["thrust_n"] / c["drag0_n"] - 1) <= 0.02, where
        assert 0.05 <= c["thrust_deduction"] <= 0.35, where
        assert 30 <= c["yplus_mean"] <= 300 and c["yplus_in_band"] >= 0.9, where
        assert c["layers"]["faces_extruded"] >= 0.95, where


def test_the_swirl_breaks_both_mirror_planes():
    """eval.symmetry must refuse the mirrors on this flow: the swirl turns one way."""
    from surrogates.symmetry import check_symmetry

    with load_dataset(PARTS[0]) as ds:
        zero = np.flatnonzero(np.isclose(ds.angle, 0.0))
        assert len(zero)
        for plane in ("z", "y"):
            with pytest.raises(ValueError, match=f"differs from its {plane}-mirror"):
                check_symmetry(ds.solid, ds.velocity, ds.speed, ds.angle, zero[:1], [plane], PARTS[0].name)
