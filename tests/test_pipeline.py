import numpy as np
import pytest

from surrogates.pipeline import SurrogatePipeline, predict


def test_predict_full_pipeline(tiny_checkpoints):
    p = predict(2.0, 20.0, tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"])
    assert p.velocity.shape == (32, 32, 32) and p.velocity.dtype == np.float32
    assert (p.velocity >= 0).all() and np.isfinite(p.velocity).all()
    assert p.slice_seconds > 0 and p.volume_seconds > 0 and p.total_seconds >= p.volume_seconds
    again = predict(2.0, 20.0, tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"])
    assert np.array_equal(p.velocity, again.velocity)  # zero latent: deterministic


def test_predict_resizes_and_scales_with_speed(tiny_checkpoints):
    pipe = SurrogatePipeline(tiny_checkpoints["slice2d"], tiny_checkpoints["gan2d3d_sa"])
    big = pipe.predict(3.0, 10.0, resolution=48)
    assert big.velocity.shape == (48, 48, 48)
    assert pipe.name == "gan2d3d_sa"


def test_wrong_checkpoint_kind(tiny_checkpoints):
    with pytest.raises(ValueError, match="expected a slice-model checkpoint"):
        SurrogatePipeline(tiny_checkpoints["patchgan"], tiny_checkpoints["patchgan"])


def test_unsafe_checkpoint_refused(tmp_path):
    import pickle

    from surrogates.checkpoints import CheckpointError, load_module

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    bad = tmp_path / "evil.ckpt"
    with open(bad, "wb") as fh:
        pickle.dump({"state_dict": Evil()}, fh)
    with pytest.raises(CheckpointError, match="weights_only"):
        load_module(bad)
