import numpy as np
import pytest

from surrogates.data.build import build_synthetic


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """6 synthetic conditions at 32^3: speeds 1, 2, 3 m/s x angles 0, 40 deg."""
    path = tmp_path_factory.mktemp("data") / "tiny_32.h5"
    build_synthetic(path, 32, "1:3:1", "0:40:40")
    return path


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """12 synthetic conditions at 32^3 (4 speeds x 3 angles), for splits and training."""
    path = tmp_path_factory.mktemp("data") / "small_32.h5"
    build_synthetic(path, 32, "1:4:1", "0:40:20")
    return path


def run_checkpoint(root, model: str, name: str = "last.ckpt"):
    """The newest ``name`` a training run of ``model`` wrote under ``root``/outputs/train/."""
    hits = sorted((root / "outputs" / "train" / model).glob(f"*/checkpoints/{name}"))
    assert hits, f"no {name} under {root}/outputs/train/{model}/*/checkpoints/"
    return hits[-1]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@pytest.fixture(scope="session")
def tiny_checkpoints(small_dataset, tmp_path_factory):
    """slice2d, patchgan and gan2d3d_sa trained for 2 batches at 32^3; {name: last.ckpt path}."""
    from surrogates.training.fit import train
    from tests.hydra_utils import compose_cfg

    root = tmp_path_factory.mktemp("ckpts")
    out = {}
    for model in ("slice2d", "patchgan", "gan2d3d_sa"):
        cfg = compose_cfg(
            overrides=[
                f"model={model}",
                "data.resolution=32",
                f"data.path={small_dataset}",
                "data.build_if_missing=false",
                "data.batch_size=2",
                f"paths.root_dir={root}",
                "trainer.max_epochs=1",
                "trainer.limit_train_batches=2",
                "trainer.limit_val_batches=1",
                "~logger",
            ]
        )
        train(cfg)
        out[model] = run_checkpoint(root, model)
    return out


from tests.rans_fake import foam  # noqa: E402,F401  (the fake OpenFOAM fixture of the RANS build tests)
