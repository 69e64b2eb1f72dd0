import numpy as np
import pytest
import torch

from surrogates.data.datamodule import WakeDataModule, WakeVolumes, split_conditions
from surrogates.data.dataset import load_dataset
from surrogates.data.slices import axis_slices


def test_split_is_seeded_and_disjoint():
    s = np.repeat(np.arange(1, 11, dtype=float), 5)
    a = np.tile(np.arange(0, 25, 5, dtype=float), 10)
    sp1, sp2 = split_conditions(s, a, seed=3), split_conditions(s, a, seed=3)
    assert all(np.array_equal(x, y) for x, y in zip((sp1.train, sp1.val, sp1.test), (sp2.train, sp2.val, sp2.test)))
    allidx = np.concatenate([sp1.train, sp1.val, sp1.test])
    assert sorted(allidx.tolist()) == list(range(50))
    assert len(sp1.val) == 5 and len(sp1.test) == 5
    assert not np.array_equal(split_conditions(s, a, seed=4).test, sp1.test)


def test_holdout_withholds_whole_range():
    s = np.repeat(np.arange(1, 11, dtype=float), 5)
    a = np.tile(np.arange(0, 25, 5, dtype=float), 10)
    sp = split_conditions(s, a, holdout_angle=(20, 20))
    assert set(a[sp.test].tolist()) == {20.0} and len(sp.test) == 10
    assert 20.0 not in set(a[sp.train].tolist()) | set(a[sp.val].tolist())
    sp = split_conditions(s, a, holdout_speed=(8, 10))
    assert s[sp.train].max() < 8 and s[sp.test].min() >= 8
    with pytest.raises(ValueError, match="holdout"):
        split_conditions(s, a, holdout_speed=(100, 200))


def test_batches(small_dataset):
    dm = WakeDataModule(path=str(small_dataset), resolution=32, batch_size=3, build_if_missing=False)
    dm.setup("fit")
    b = next(iter(dm.train_dataloader()))
    assert b["volume"].shape == (3, 1, 32, 32, 32)
    assert b["horizontal"].shape == (3, 1, 32, 32) and b["vertical"].shape == (3, 1, 32, 32)
    assert b["speed"].shape == (3,) and b["angle"].shape == (3,)
    # normalised by U: far field about 1
    assert torch.allclose(b["volume"][:, 0, 0, 0, 0], torch.ones(3), atol=3e-3)
    h, v = axis_slices(b["volume"])
    assert torch.equal(h, b["horizontal"]) and torch.equal(v, b["vertical"])
    ds = load_dataset(small_dataset)
    i = int(b["index"][0])
    ref = torch.from_numpy(ds.velocity[i] / ds.speed[i])
    assert torch.allclose(b["volume"][0, 0], ref)


def test_resolution_mismatch(small_dataset):
    dm = WakeDataModule(path=str(small_dataset), resolution=64, build_if_missing=False)
    with pytest.raises(ValueError, match="resolution"):
        dm.setup("fit")


def test_mirror_flips_y_and_negates_angle(small_dataset):
    ds = load_dataset(small_dataset)
    idx = [int(np.flatnonzero(ds.angle == 40)[0])]
    plain = WakeVolumes(small_dataset, idx)[0]
    mirrored = WakeVolumes(small_dataset, idx, mirror=True)
    torch.manual_seed(0)
    seen = {float(mirrored[0]["angle"]) for _ in range(20)}
    assert seen == {40.0, -40.0}
    while True:
        m = mirrored[0]
        if float(m["angle"]) < 0:
            break
    assert torch.equal(m["volume"], torch.flip(plain["volume"], dims=[2]))


def test_loader_with_two_forked_workers_reads_every_condition(small_dataset):
    """h5py handles are not fork-safe: each forked worker must open the file itself."""
    import torch
    from torch.utils.data import DataLoader

    from surrogates.data.datamodule import WakeVolumes

    ds = WakeVolumes(small_dataset, range(12))
    ds.data.velocity[0]  # the parent has the file open before the fork
    loader = DataLoader(ds, batch_size=3, num_workers=2, multiprocessing_context="fork")
    seen = torch.cat([b["index"] for b in loader])
    assert sorted(seen.tolist()) == list(range(12))
    first = next(iter(loader))["volume"][0]
    assert torch.allclose(
        first, torch.from_numpy(ds.data.velocity[0] / float(ds.data.speed[0])).float()[None], atol=1e-3
    )
