"""Joining dataset files of one grid: conditions, order, duplicates, metadata, refusals."""

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from surrogates.data.__main__ import main
from surrogates.data.build import build_synthetic
from surrogates.data.dataset import DatasetError, load_dataset
from surrogates.data.merge import merge_datasets


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    d = tmp_path_factory.mktemp("merge")
    a, _ = build_synthetic(d / "a.h5", 16, "1.0,2.0", "0,30", workers=1)
    b, _ = build_synthetic(d / "b.h5", 16, "2.0,3.0", "30,45", workers=1)
    return a, b


def _fields(path):
    with load_dataset(path) as ds:
        return {
            (round(float(s), 3), round(float(a), 3)): np.asarray(ds.velocity[i], np.float32)
            for i, (s, a) in enumerate(zip(ds.speed, ds.angle))
        }


def test_merge_keeps_every_condition_once_in_angle_speed_order(parts, tmp_path):
    a, b = parts
    rep = merge_datasets([a, b], tmp_path / "m.h5")
    fa, fb, fm = _fields(a), _fields(b), _fields(tmp_path / "m.h5")
    assert set(fm) == set(fa) | set(fb)
    assert rep.n_conditions == len(set(fa) | set(fb)) == 7  # (2, 30) is in both
    for k, v in fm.items():
        np.testing.assert_array_equal(v, fa.get(k, fb.get(k)))
    with load_dataset(tmp_path / "m.h5") as ds:
        keys = list(zip(ds.angle.tolist(), ds.speed.tolist()))
        assert keys == sorted(keys)
        with load_dataset(a) as da:
            assert ds.source == da.source
        assert [m["conditions"] for m in ds.metadata["merged_from"]] == [4, 4]
    assert len(rep.duplicates) == 1 and "U=2 m/s, angle=30 deg" in rep.duplicates[0]
    # the synthetic generator draws one condition the same way in both files
    assert "difference 0 m/s" in rep.duplicates[0]


def test_merge_metadata_follows_the_kept_rows_and_drops_supplied_left_outs(parts, tmp_path):
    a, b = (shutil.copy(p, tmp_path / p.name) for p in parts)
    a, b = Path(a), Path(b)
    for p in (a, b):
        with h5py.File(p, "r+") as f:
            sp, an = f["speed"][()], f["angle"][()]
            meta = json.loads(f.attrs["metadata"])
            meta["conditions"] = [{"speed": float(s), "angle": float(g), "tag": p.name} for s, g in zip(sp, an)]
            meta["left_out"] = (
                ["U=3 m/s, angle=0 deg: not solved yet", "U=7 m/s, angle=0 deg: not solved yet"]
                if p == a
                else ["U=9 m/s, angle=0 deg: diverged", "U=7 m/s, angle=0 deg: not converged in 1000 iterations"]
            )
            f.attrs["metadata"] = json.dumps(meta)
    merge_datasets([a, b], tmp_path / "m.h5")
    with load_dataset(tmp_path / "m.h5") as ds:
        conds = ds.metadata["conditions"]
        assert [(c["speed"], c["angle"]) for c in conds] == list(zip(ds.speed.tolist(), ds.angle.tolist()))
        assert [c["tag"] for c in conds if (c["speed"], c["angle"]) == (2.0, 30.0)] == ["a.h5"]
        # each condition once, with the later part's reason
        assert ds.metadata["left_out"] == [
            "U=3 m/s, angle=0 deg: not solved yet",
            "U=9 m/s, angle=0 deg: diverged",
            "U=7 m/s, angle=0 deg: not converged in 1000 iterations",
        ]
    # a part that supplies a condition another lists as left out clears it
    c, _ = build_synthetic(tmp_path / "c.h5", 16, "3.0", "0", workers=1)
    merge_datasets([a, c], tmp_path / "m2.h5")
    with load_dataset(tmp_path / "m2.h5") as ds:
        assert "U=3 m/s, angle=0 deg: not solved yet" not in ds.metadata.get("left_out", [])


def test_merge_refuses_another_grid_naming_both_files(parts, tmp_path):
    a, _ = parts
    other, _ = build_synthetic(tmp_path / "r32.h5", 32, "1.0", "0", workers=1)
    with pytest.raises(DatasetError, match=r"r32\.h5: attrs/resolution is 32; expected 16 as in .*a\.h5"):
        merge_datasets([a, other], tmp_path / "m.h5")
    assert not (tmp_path / "m.h5").exists()
    moved, _ = build_synthetic(tmp_path / "moved.h5", 16, "1.0", "0", workers=1)
    with h5py.File(moved, "r+") as f:
        f["solid"][0, 0, 0] = not f["solid"][0, 0, 0]
    with pytest.raises(DatasetError, match=r"moved\.h5: solid differs from .*a\.h5 in 1 voxels"):
        merge_datasets([a, moved], tmp_path / "m.h5")


def test_merge_refuses_writing_over_an_input_and_a_single_file(parts):
    a, b = parts
    before = a.read_bytes()
    with pytest.raises(ValueError, match="is one of the inputs"):
        merge_datasets([a, b], a)
    assert a.read_bytes() == before
    with pytest.raises(ValueError, match="at least two"):
        merge_datasets([a], a.parent / "x.h5")


def test_merge_command_line(parts, tmp_path, capsys):
    a, b = parts
    assert main(["merge", str(a), str(b), "--out", str(tmp_path / "m.h5")]) == 0
    out = capsys.readouterr().out
    assert "7 conditions" in out and "duplicate: U=2 m/s, angle=30 deg" in out


def _edit(src, dst, fn):
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        fn(f)
    return dst


def test_merge_refuses_copies_of_one_condition_that_disagree_unless_told_to_keep_the_first(parts, tmp_path):
    a, b = parts

    def faster(f):  # (2 m/s, 30 deg) solved to another answer: 0.5 m/s more everywhere
        i = [k for k in range(len(f["speed"])) if abs(f["speed"][k] - 2) < 1e-3 and abs(f["angle"][k] - 30) < 1e-3][0]
        f["velocity"][i] = f["velocity"][i] + 0.5

    other = _edit(b, tmp_path / "b2.h5", faster)
    with pytest.raises(
        DatasetError, match=r"b2.h5: U=2 m/s, angle=30 deg differs from its copy in .*a.h5 by 0.50?\d* m/s \(25% of U\)"
    ):
        merge_datasets([a, other], tmp_path / "m.h5")
    assert not (tmp_path / "m.h5").exists()
    rep = merge_datasets([a, other], tmp_path / "m.h5", on_conflict="first")
    assert "max |v| difference 0.5" in rep.duplicates[0]


def test_merge_refuses_files_of_another_case(parts, tmp_path):
    a, b = parts

    def case(mesh):
        def fn(f):
            meta = json.loads(f.attrs["metadata"])
            meta["case"] = {"mesh": mesh, "residual": 1e-4}
            f.attrs["metadata"] = json.dumps(meta)

        return fn

    ca = _edit(a, tmp_path / "ca.h5", case("medium"))
    cb = _edit(b, tmp_path / "cb.h5", case("coarse"))
    with pytest.raises(
        DatasetError, match=r"cb.h5: metadata.case differs from .*ca.h5 \(mesh: got 'coarse', expected 'medium'\)"
    ):
        merge_datasets([ca, cb], tmp_path / "m.h5")


def test_merge_reads_a_setting_added_after_a_file_was_written_as_its_default(parts, tmp_path):
    """A part written before ``turbulence`` existed was built with kOmegaSST: it joins a part
    that records it, and not one that records the other model."""
    from dataclasses import asdict

    from surrogates.data.rans.case import CaseSettings

    a, b = parts
    new = asdict(CaseSettings())
    old = {k: v for k, v in new.items() if k not in ("turbulence", "background_cells")}

    def case(c):
        def fn(f):
            meta = json.loads(f.attrs["metadata"])
            meta["case"] = c
            f.attrs["metadata"] = json.dumps(meta)

        return fn

    co = _edit(a, tmp_path / "old.h5", case(old))
    cn = _edit(b, tmp_path / "new.h5", case(new))
    rep = merge_datasets([co, cn], tmp_path / "m.h5")
    assert rep.n_conditions == 7  # (2 m/s, 30 deg) is in both
    ck = _edit(b, tmp_path / "ke.h5", case({**new, "turbulence": "realizableKE"}))
    with pytest.raises(DatasetError, match=r"turbulence: got 'realizableKE', expected 'kOmegaSST'"):
        merge_datasets([co, ck], tmp_path / "m2.h5")


@pytest.mark.slow
def test_merge_onto_a_full_disk_ends_in_one_line_without_a_crash(parts, tmp_path):
    """A real full disk (an 8 KiB tmpfs, mounted as root): exit 2, one line, nothing left there."""
    import subprocess
    import sys

    mnt = tmp_path / "full"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (needs root): the full-disk path is covered by the simulated test")
    try:
        a, b = parts
        r = subprocess.run(
            [sys.executable, "-m", "surrogates.data", "merge", str(a), str(b), "--out", str(mnt / "m.h5")],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parents[3],
        )
        assert r.returncode == 2, (r.returncode, r.stderr)
        assert "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0
        assert "no space left on device" in r.stderr.lower()
        assert list(mnt.iterdir()) == []
    finally:
        subprocess.run(["umount", str(mnt)])
