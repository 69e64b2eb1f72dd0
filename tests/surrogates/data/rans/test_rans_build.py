"""The RANS build as a hostile user drives it: stopped, resumed, reused, run twice, starved, fed
corrupt case folders. Runs the real build (spawned workers, locks, signals) against a stand-in
for the OpenFOAM tools (tests/fake_openfoam/foam.py), so every case here takes seconds."""

import json
from pathlib import Path

import numpy as np
import pytest

from surrogates.data.rans import conditions
from tests.rans_fake import ROOT, _cli, _main


def test_a_build_solves_samples_and_a_rerun_reuses_every_case(tmp_path, foam, capsys):
    from surrogates.data.dataset import load_dataset

    code, out, err = _main(_cli(tmp_path), capsys)
    assert code == 0, err
    assert "wrote" in out and "2 of 2 conditions" in out
    assert sorted(foam.runs()) == ["U2.000_A0.000", "U3.000_A0.000"]
    # one mesh per heading and layer band (2 m/s in the mid band, 3 m/s in the high one)
    assert sorted(name.split(".")[1] for name in foam.runs("blockMesh")) == ["mesh_A0", "mesh_A0"]
    assert sorted(p.name for p in (tmp_path / ROOT).glob("mesh_*")) == ["mesh_A0.000_high", "mesh_A0.000_mid"]
    rec = json.loads((tmp_path / ROOT / "U3.000_A0.000" / "provenance.json").read_text())
    assert rec["finished"] and rec["converged"] and rec["identity"]["residual_target"] == 1e-4
    assert rec["identity"]["levels"] == {"hull": 5, "hull_near": 4, "wake": 2, "far": 1}
    with load_dataset(tmp_path / "r.h5") as ds:
        assert sorted(ds.speed.tolist()) == [2.0, 3.0]
        assert ds.metadata["conditions"][0]["mesh"] == "coarse"
        np.testing.assert_allclose(ds.velocity[0][~ds.solid], ds.speed[0], rtol=1e-3)
    code, out, _ = _main(_cli(tmp_path), capsys)
    assert code == 0 and len(foam.runs()) == 2  # nothing solved again
    assert not list((tmp_path / ROOT).glob("*.lock"))


def test_a_case_solved_with_other_settings_is_solved_again_naming_the_field(tmp_path, foam, capsys):
    # the hostile case: a 1-iteration "converged" smoke test with --residual 0.5, then a default build
    code, _, err = _main(_cli(tmp_path, "--residual", "0.5", speeds="3"), capsys)
    assert code == 0, err
    assert json.loads((tmp_path / ROOT / "U3.000_A0.000" / "provenance.json").read_text())["iterations"] == 1
    code, out, err = _main(_cli(tmp_path), capsys)
    assert code == 0, err
    assert (
        "U=3 m/s, angle=0 deg: solved with other settings (residual_target: got 0.5, expected 0.0001); solved again"
        in out
    )
    assert foam.runs().count("U3.000_A0.000") == 2
    assert json.loads((tmp_path / ROOT / "U3.000_A0.000" / "provenance.json").read_text())["iterations"] > 1


def test_collect_refuses_cases_of_other_settings_and_a_mesh_of_other_levels_is_rebuilt(tmp_path, foam, capsys):
    assert _main(_cli(tmp_path, "--residual", "0.5"), capsys)[0] == 0
    code, out, _ = _main(_cli(tmp_path, "--collect"), capsys)
    assert code == 2 or "left out" in out
    # a coarse case copied under medium/ is not collected as medium
    import shutil

    shutil.copytree(tmp_path / ROOT, tmp_path / "cases" / "medium")
    args = [a if a != "coarse" else "medium" for a in _cli(tmp_path, "--collect", "--residual", "0.5")]
    code, out, err = _main(args, capsys)
    assert code == 2 and "mesh: got 'coarse', expected 'medium'" in err
    # mesh.json of other levels: the heading is meshed again
    mesh = tmp_path / ROOT / "mesh_A0.000_high" / "mesh.json"
    info = json.loads(mesh.read_text())
    info["identity"]["levels"]["wake"] = 7
    mesh.write_text(json.dumps(info))
    assert _main(_cli(tmp_path, "--residual", "0.5", speeds="4"), capsys)[0] == 0
    assert len(foam.runs("blockMesh")) == 3


def test_a_folder_holding_another_condition_or_bad_voxels_is_left_out_naming_the_file(tmp_path, foam, capsys):
    import shutil

    assert _main(_cli(tmp_path, speeds="2"), capsys)[0] == 0
    root = tmp_path / ROOT
    src = root / "U2.000_A0.000"
    # a folder U2.4 holding the 2 m/s solve (same layer band), its record edited to say 2.4 m/s
    shutil.copytree(src, root / "U2.400_A0.000")
    rec = json.loads((src / "provenance.json").read_text())
    rec.update(speed=2.4, identity={**rec["identity"]})
    (root / "U2.400_A0.000" / "provenance.json").write_text(json.dumps(rec))
    # a folder U1.5 with the record of 2 m/s: another condition
    shutil.copytree(src, root / "U1.500_A0.000")
    # a folder U1.8 whose magnitudes are negative
    shutil.copytree(src, root / "U1.800_A0.000")
    rec["speed"] = 1.8
    (root / "U1.800_A0.000" / "provenance.json").write_text(json.dumps(rec))
    with np.load(root / "U1.800_A0.000" / "voxels.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["speed_32"] = np.full_like(arrays["speed_32"], -1.0)
    np.savez(root / "U1.800_A0.000" / "voxels.npz", **arrays)
    code, out, err = _main(_cli(tmp_path, "--collect", speeds="1.5,1.8,2,2.4"), capsys)
    assert code == 0, err
    assert "1 of 4 conditions, 3 left out" in out
    assert "U=2.4 m/s, angle=0 deg: " in out and "far field is 0.833 U at U = 2.4 m/s" in out
    assert "U=1.5 m/s, angle=0 deg: it holds U=2 m/s, angle=0 deg, not this condition" in out
    assert "U=1.8 m/s, angle=0 deg: " in out and "negative magnitudes" in out
    # a build solves the three again
    code, out, err = _main(_cli(tmp_path, speeds="1.5,1.8,2,2.4"), capsys)
    assert code == 0, err
    assert "4 of 4 conditions" in out
    assert sorted(foam.runs()) == ["U1.500_A0.000", "U1.800_A0.000", "U2.000_A0.000", "U2.400_A0.000"]


def test_a_solver_returning_another_speed_is_a_failure_of_the_case(tmp_path, foam, capsys, monkeypatch):
    monkeypatch.setenv("FAKE_FOAM_SPEED", "0.5")
    code, out, err = _main(_cli(tmp_path, speeds="2,3"), capsys)
    assert code == 2 and "no converged condition" in err
    rec = json.loads((tmp_path / ROOT / "U2.000_A0.000" / "provenance.json").read_text())
    assert not rec["converged"] and "far field is 0.500 U" in rec["failure"]


@pytest.mark.parametrize(
    "content,match",
    [
        ("[]", "holds list; expected a JSON object"),
        ("null", "holds NoneType; expected a JSON object"),
        ('{"angle": 0, "converged": true, "identity": {}}', "field 'speed' missing"),
        ('{"speed": 2, "angle": 0, "converged": "no", "identity": {}}', "field 'converged' is 'no'; expected bool"),
        ('{"speed": 2, "ang', "not valid JSON"),
    ],
)
@pytest.mark.slow  # builds in spawned workers, 6-11 s each: the fast suite stays under 5 min
def test_a_corrupt_record_is_named_left_out_by_collect_and_solved_again_by_a_build(
    tmp_path, foam, capsys, content, match
):
    assert _main(_cli(tmp_path), capsys)[0] == 0
    f = tmp_path / ROOT / "U2.000_A0.000" / "provenance.json"
    f.write_text(content)
    code, out, err = _main(_cli(tmp_path, "--collect"), capsys)
    assert code == 0 and f"left out: U=2 m/s, angle=0 deg: {f}: " in out and match in out
    code, out, err = _main(_cli(tmp_path), capsys)
    assert code == 0 and "2 of 2 conditions" in out and match in out
    assert foam.runs().count("U2.000_A0.000") == 2


def test_a_truncated_voxels_file_is_named_and_the_case_solved_again(tmp_path, foam, capsys):
    assert _main(_cli(tmp_path), capsys)[0] == 0
    vox = tmp_path / ROOT / "U3.000_A0.000" / "voxels.npz"
    vox.write_bytes(vox.read_bytes()[:200])
    code, out, err = _main(_cli(tmp_path, "--collect"), capsys)
    assert code == 0 and "unreadable (BadZipFile" in out and str(vox) in out
    assert _main(_cli(tmp_path), capsys)[0] == 0
    assert foam.runs().count("U3.000_A0.000") == 2


@pytest.mark.slow  # builds in spawned workers, 6-11 s each: the fast suite stays under 5 min
def test_a_grid_sampled_later_comes_from_the_kept_solution_without_solving(tmp_path, foam, capsys):
    from surrogates.data.dataset import load_dataset

    assert _main(_cli(tmp_path), capsys)[0] == 0
    code, out, err = _main(_cli(tmp_path, "--collect", res=64, sample="32,64"), capsys)
    assert "rerun the build without --collect and with --sample including 64" in (out + err)
    code, out, err = _main(_cli(tmp_path, res=64, sample="32,64"), capsys)
    assert code == 0, err
    assert len(foam.runs()) == 2 and len(foam.runs("postProcess")) == 4  # resampled, not solved
    with load_dataset(tmp_path / "r.h5") as ds:
        assert ds.resolution == 64 and ds.n_conditions == 2


def test_conditions_closer_than_the_folder_precision_are_refused_and_minus_zero_is_zero():
    assert conditions.condition_name(2, 0.004) != conditions.condition_name(2, 0.0)
    assert conditions.condition_name(2, -0.0) == conditions.condition_name(2, 0.0) == "U2.000_A0.000"
    assert conditions.plan_conditions("2", "0,0.004") == [(2.0, 0.0), (2.0, 0.004)]
    with pytest.raises(ValueError, match="--speeds: 2 m/s, 0 deg and 2.0004 m/s, 0 deg are one condition"):
        conditions.plan_conditions("2,2.0004", "0")
    assert conditions.plan_conditions("2", "-0") == [(2.0, 0.0)]
    assert conditions.plan_conditions("2", "-10:10:10") == [(2.0, -10.0), (2.0, 0.0), (2.0, 10.0)]


@pytest.mark.parametrize(
    "extra,match",
    [
        (["--sample", "100", "--resolution", "100"], "--sample 100: expected resolutions from 8, 16, 32, 64, 128, 256"),
        (["--sample", "abc"], "--sample: expected comma-separated whole numbers"),
        (["--timeout", "0"], "--timeout: expected seconds >= 1"),
        (["--timeout", "nan"], "--timeout: expected seconds >= 1"),
        (["--speeds", "0.1:1e9:0.1"], "--speeds: '0.1:1e9:0.1' has 1e+10 values; expected at most 100000"),
    ],
)
def test_bad_options_are_refused_before_any_solve(tmp_path, foam, capsys, extra, match):
    args = _cli(tmp_path)
    for i in range(0, len(extra), 2):
        k = args.index(extra[i]) if extra[i] in args else None
        if k is None:
            args += extra[i : i + 2]
        else:
            args[k + 1] = extra[i + 1]
    code, out, err = _main(args, capsys)
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1
    assert foam.runs("blockMesh") == []


def test_huge_iteration_caps_and_negative_ranges_are_read_as_options(tmp_path, foam, capsys):
    from surrogates.data.__main__ import main

    with pytest.raises(SystemExit):
        main(_cli(tmp_path, "--max-iterations", "100000000000000000000"))
    assert "--max-iterations: expected a whole number in 10..1000000" in capsys.readouterr().err
    code, out, err = _main(_cli(tmp_path, speeds="2", angles="-10:10:10"), capsys)
    assert code == 0, err and "3 of 3 conditions" in out


def test_a_cases_path_openfoam_cannot_use_is_refused_up_front(tmp_path, foam, capsys):
    args = _cli(tmp_path)
    args[args.index("--cases") + 1] = str(tmp_path / "my cases")
    code, out, err = _main(args, capsys)
    assert code == 2 and "OpenFOAM refuses paths holding ' '" in err
    assert foam.runs("blockMesh") == []


def test_an_out_folder_that_takes_no_file_is_found_before_solving(tmp_path, foam, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "sub").write_text("a file where a folder is expected")
    code, out, err = _main(_cli(tmp_path, out="ro/sub/r.h5"), capsys)
    assert code == 2 and "--out" in err and foam.runs("blockMesh") == []


@pytest.mark.slow  # builds in spawned workers, 6-11 s each: the fast suite stays under 5 min
def test_a_shard_writes_no_file_until_every_condition_is_done(tmp_path, foam, capsys):
    code, out, _ = _main(_cli(tmp_path, "--shard", "0/2", speeds="1,2,3,4"), capsys)
    assert code == 0 and "not written: 2 of the 4 conditions" in out
    assert not (tmp_path / "r.h5").exists()
    code, out, _ = _main(_cli(tmp_path, "--shard", "1/2", speeds="1,2,3,4"), capsys)
    assert code == 0 and "4 of 4 conditions" in out and (tmp_path / "r.h5").exists()


def test_a_solver_killed_from_outside_stops_the_build_in_one_line_recording_nothing(
    tmp_path, foam, capsys, monkeypatch
):
    monkeypatch.setenv("FAKE_FOAM_FAIL", "simpleFoam:KILL")
    code, out, err = _main(_cli(tmp_path), capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "simpleFoam was killed by SIGKILL from outside the build" in err and "nothing recorded" in err
    assert not list((tmp_path / ROOT).glob("U*/provenance.json"))
    assert len(foam.runs()) == 1  # stopped at the first: no condition marked failed for good
    monkeypatch.delenv("FAKE_FOAM_FAIL")
    code, out, err = _main(_cli(tmp_path), capsys)
    assert code == 0 and "2 of 2 conditions" in out


def test_a_genuine_solver_failure_is_recorded_with_its_log_kept(tmp_path, foam, capsys, monkeypatch):
    monkeypatch.setenv("FAKE_FOAM_FAIL", "simpleFoam:1")
    code, out, err = _main(_cli(tmp_path, speeds="2"), capsys)
    assert code == 2 and "no converged condition" in err
    rec = json.loads((tmp_path / ROOT / "U2.000_A0.000" / "provenance.json").read_text())
    log = rec["failure"].split("(log: ")[1].rstrip(")")
    assert "failed with exit 1" in rec["failure"] and Path(log).exists()
    monkeypatch.setenv("FAKE_FOAM_FAIL", "blockMesh:1")
    code, out, err = _main(_cli(tmp_path, speeds="2", angles="10"), capsys)
    rec = json.loads((tmp_path / ROOT / "U2.000_A10.000" / "provenance.json").read_text())
    log = rec["failure"].split("(log: ")[1].rstrip(")")
    assert "blockMesh failed with exit 1" in rec["failure"] and Path(log).exists() and "logs" in log


def test_a_full_disk_is_a_machine_fault_not_a_condition_failure(tmp_path, monkeypatch):
    from surrogates.data.rans import processes, solver

    (tmp_path / "log.blockMesh").write_text("--> FOAM FATAL IO ERROR: error in IOstream\n")
    monkeypatch.setattr(solver, "run_child", lambda *a, **k: 1)
    monkeypatch.setattr(solver, "free_mib", lambda p: 0.5)
    with pytest.raises(processes.MachineFault, match="blockMesh failed: no space left on device"):
        solver.run_step(tmp_path, "blockMesh")


def _tiny_header(ds_mod, R):
    """An R^3 all-water header for the writer's own checks (no hull, goal near the corner)."""
    return ds_mod.DatasetHeader(
        resolution=R,
        solid=np.zeros((R,) * 3, bool),
        goal_index=(1, 1, 1),
        domain_m=(8.0,) * 3,
        origin_m=(0.0,) * 3,
        source="test",
    )


def test_the_dataset_writer_turns_a_full_disk_at_close_into_one_line(tmp_path, monkeypatch):
    import errno

    import h5py

    from surrogates.data import dataset as ds_mod

    real_close = h5py.File.close
    calls = {"n": 0}

    def close(self):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError(
                "Can't close dataset (file write failed: time = now, filename = 'x', "
                "errno = 28, error message = 'No space left on device')"
            )
        return real_close(self)

    monkeypatch.setattr(h5py.File, "close", close)
    R = 8
    header = _tiny_header(ds_mod, R)
    with pytest.raises(OSError) as exc:
        ds_mod.write_dataset(tmp_path / "x.h5", header, [(0, 1.0, 0.0, np.ones((R,) * 3))], 1)
    assert exc.value.errno == errno.ENOSPC and "no space left on device while writing" in str(exc.value)
    assert not list(tmp_path.iterdir())


def test_negative_magnitudes_are_refused_where_a_dataset_is_written(tmp_path):
    from surrogates.data import dataset as ds_mod

    R = 8
    header = _tiny_header(ds_mod, R)
    with pytest.raises(ValueError, match=r"velocity\[0\].*magnitudes >= 0 m/s.*min -1"):
        ds_mod.write_dataset(tmp_path / "x.h5", header, [(0, 1.0, 0.0, -np.ones((R,) * 3))], 1)
