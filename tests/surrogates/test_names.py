"""A name is a label, never a path, and never a built-in row's (issue 40, defects 1 and 3)."""

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from evaluation.score.selection import checkpoint_sources
from surrogates.checkpoints.loading import CheckpointError, check_unpacked_size, read_checkpoint
from surrogates.names import check_name, check_overrides, check_unique

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "bad",
    [
        "../../victim",
        "/tmp/victim2",
        "a/b",
        "..",
        ".hidden",
        "a..b",
        "",
        "x" * 81,
        "name with space",
        "a\\b",
        "tab\tname",
        "ünï",
    ],
)
def test_path_like_names_are_refused(bad):
    with pytest.raises(ValueError, match="not a valid name"):
        check_name(bad, "where")


@pytest.mark.parametrize("reserved", ["cfd", "current", "CFD", "cfd_paper_astar", "baselines"])
def test_builtin_row_names_are_reserved(reserved):
    with pytest.raises(ValueError, match="built-in row"):
        check_name(reserved, "where")
    assert check_name(reserved, "eval.run_name", reserved=False) == reserved


@pytest.mark.parametrize(
    "good", ["patchgan", "patchgan_epoch0011", "seeds0+3.expected_energy", "gan2d3d-sa", "current_nn"]
)
def test_ordinary_names_pass(good):
    assert check_name(good, "where") == good


def test_two_rows_with_one_name_are_refused():
    check_unique(["a", "b"])
    with pytest.raises(ValueError, match="two rows are named 'PatchGAN' and 'patchgan'"):
        check_unique(["PatchGAN", "b", "patchgan"])


def _ckpt_named(tmp_path: Path, name, stem="evil") -> Path:
    p = tmp_path / f"{stem}.ckpt"
    torch.save({"hyper_parameters": {"name": name}, "state_dict": {}}, p)
    return p


@pytest.mark.parametrize("name", ["../../victim", "/abs/victim", "cfd", "current"])
def test_a_checkpoint_named_like_a_path_or_baseline_is_refused_before_anything_is_written(tmp_path, name):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "thesis.tex").write_text("years of work")
    slice_ckpt = _ckpt_named(tmp_path, "slice2d", "slice")
    with pytest.raises(ValueError, match="hyper_parameters.name"):
        checkpoint_sources([str(_ckpt_named(tmp_path, name))], str(slice_ckpt))
    assert (victim / "thesis.tex").read_text() == "years of work"


@pytest.mark.slow  # subprocesses or a model load: seconds each on 2 cores
def test_run_name_override_is_checked_before_hydra_makes_a_folder(tmp_path):
    with pytest.raises(ValueError, match="eval.run_name"):
        check_overrides(["resolution=32", "eval.run_name=../../x"], ("eval.run_name",))
    check_overrides(["eval.run_name=demo_128"], ("eval.run_name",))
    out = subprocess.run(
        [sys.executable, str(REPO / "evaluate.py"), "eval.run_name=../../escaped"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [out.stderr.strip()]  # one line, no traceback
    assert "eval.run_name" in out.stderr and not (REPO.parent / "escaped").exists()


def test_an_ensemble_name_is_checked(tmp_path):
    from evaluation.score.ensembles import ensemble_sources

    with pytest.raises(ValueError, match=r"ensemble\.\.\./x: the ensemble's name"):
        ensemble_sources({"../x": {"ckpt": ["a.ckpt"]}}, "slice.ckpt")


def test_a_compressed_memory_bomb_is_refused_before_it_is_inflated(tmp_path, monkeypatch):
    p = tmp_path / "bomb.ckpt"
    torch.save({"hyper_parameters": {"name": "x"}, "big": torch.zeros(4 * 1024**2)}, p)  # 16 MiB of zeros
    assert check_unpacked_size(p) > 16 * 1024**2
    import surrogates.checkpoints.loading as ck

    monkeypatch.setattr(ck, "MAX_CHECKPOINT_BYTES", 8 * 1024**2)
    with pytest.raises(CheckpointError, match="unpacks to .* over the .* budget"):
        read_checkpoint(p)


@pytest.mark.slow  # subprocesses or a model load: seconds each on 2 cores
def test_trainings_inside_one_slurm_job_get_their_own_folders_and_a_requeue_finds_them(tmp_path):
    code = (
        "import surrogates, sys; from omegaconf import OmegaConf; "
        "c = OmegaConf.create({'a': '${run_id:' + sys.argv[1] + '}', 'b': '${run_id:' + sys.argv[1] + '}'}); "
        "assert c.a == c.b; print(c.a)"
    )
    env = {**__import__("os").environ, "SLURM_JOB_ID": "999"}
    env.pop("SLURM_ARRAY_JOB_ID", None)

    def run(**extra):
        r = subprocess.run(
            [sys.executable, "-c", code, str(tmp_path)],
            cwd=REPO,
            capture_output=True,
            text=True,
            env={**env, **extra},
            timeout=120,
        )
        assert r.returncode == 0, r.stderr
        return r.stdout.strip()

    first, second = run(), run()  # seed=1 then seed=2 in one job script
    assert (first, second) == ("slurm-999", "slurm-999-1")
    assert run(SLURM_PROCID="1") == "slurm-999-task1"  # srun -n2: the second task
    # the job is requeued: its runs come back to their own folders, in order
    assert (run(SLURM_RESTART_COUNT="1"), run(SLURM_RESTART_COUNT="1")) == ("slurm-999", "slurm-999-1")


@pytest.mark.parametrize(
    "key,value,match",
    [
        ("latents", 2.7, "latents=2.7"),
        ("latents", "two", "latents='two'"),
        ("seed", 1e30, "seed=1e\\+30"),
        ("latents", 100000, "latents=100000"),
    ],
)
def test_ensemble_counts_are_whole_and_bounded(tmp_path, key, value, match):
    from evaluation.score.ensembles import ensemble_sources

    ck = _ckpt_named(tmp_path, "m")
    with pytest.raises(ValueError, match=match):
        ensemble_sources({"e": {"ckpt": [str(ck)], key: value}}, str(ck))


def test_an_ensemble_member_listed_twice_is_refused(tmp_path):
    from evaluation.score.ensembles import ensemble_sources

    ck = _ckpt_named(tmp_path, "m")
    with pytest.raises(ValueError, match="listed twice"):
        ensemble_sources({"e": {"ckpt": [str(ck), str(ck)]}}, str(ck))


@pytest.mark.parametrize("override", ["eval.bootstrap=1000000000", "eval.n_starts=1000000"])
def test_count_options_are_bounded_and_named(override):
    from evaluation.score.options import EvalOptions
    from tests.hydra_utils import compose_cfg

    key, _, value = override.partition("=")
    with pytest.raises(ValueError, match=f"{key}={value}: at most"):
        EvalOptions.from_config(compose_cfg("evaluate", overrides=[override]).eval)


def test_a_conditions_record_of_the_wrong_types_is_named(tmp_path):
    from surrogates.checkpoints.loading import checkpoint_conditions

    p = tmp_path / "c.ckpt"
    torch.save({"conditions": {"source": "synthetic-wake-v3", "train": [["a", None]], "val": []}}, p)
    with pytest.raises(CheckpointError, match=r"c.ckpt: conditions.train: expected a list of \(speed m/s, angle deg\)"):
        checkpoint_conditions(p)


@pytest.mark.slow  # subprocesses or a model load: seconds each on 2 cores
def test_predict_far_outside_any_range_is_refused_by_name(tiny_checkpoints):
    from surrogates.inference.pipeline import ExtrapolationError, SurrogatePipeline

    pipe = SurrogatePipeline(tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], allow_extrapolation=True)
    for speed in (1e30, 1e39):
        with pytest.raises(ExtrapolationError, match="even extrapolating"):
            pipe.predict(speed, 10.0, 32)


def test_nan_ranges_and_examples_are_named():
    from evaluation.score.options import EvalOptions
    from surrogates.data.ranges import parse_range
    from tests.hydra_utils import compose_cfg

    with pytest.raises(ValueError, match="--speeds: expected finite numbers"):
        parse_range("nan:nan:1", "speeds")
    ev = compose_cfg("evaluate").eval
    ev.examples = [[float("nan"), 5.0]]
    with pytest.raises(ValueError, match="eval.examples"):
        EvalOptions.from_config(ev)


@pytest.mark.slow  # subprocesses or a model load: seconds each on 2 cores
def test_hyperparameters_declaring_a_huge_network_are_refused_before_it_is_built(tmp_path):
    from surrogates.checkpoints.loading import load_module

    ck = read_checkpoint(REPO / "checkpoints" / "patchgan" / "model.ckpt")
    ck["hyper_parameters"]["generator"]["latent_dim"] = 1_000_000  # about 2 GB of projection weights
    bad = tmp_path / "huge.ckpt"
    torch.save(ck, bad)
    with pytest.raises(CheckpointError, match=r"declare a VolumeGAN of [\d,]+ MiB, but the file stores 16.\d MiB"):
        load_module(bad)


def test_shipped_files_of_one_model_are_told_apart_by_their_folder(tmp_path):
    import shutil

    from evaluation.score.selection import checkpoint_sources

    root = Path(__file__).resolve().parents[2] / "checkpoints"
    for folder in ("patchgan", "patchgan_rans", "other"):
        (tmp_path / folder).mkdir()
        shutil.copy(root / "patchgan" / "model.ckpt", tmp_path / folder / "model.ckpt")
    rows = checkpoint_sources(
        [str(tmp_path / f / "model.ckpt") for f in ("patchgan", "patchgan_rans", "other")],
        str(root / "slice2d" / "model.ckpt"),
    )
    assert [r.name for r in rows] == ["patchgan", "patchgan_rans", "patchgan_other"]
