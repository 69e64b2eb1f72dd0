import numpy as np
import pytest
import torch

from surrogates.inference.pipeline import SurrogatePipeline, predict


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
    # the networks give v / U: the pipeline multiplies by the speed (and clips at 0)
    s, a = torch.tensor([3.0]), torch.tensor([10.0])
    with torch.no_grad():
        planes = pipe.slice_net(s, a, torch.zeros(1, pipe.slice_net.latent_dim))
        v_over_u = pipe.volume_net(planes[:, :1], planes[:, 1:], s, a, torch.zeros(1, pipe.volume_net.latent_dim))[0, 0]
    native = pipe.predict(3.0, 10.0).velocity
    assert np.allclose(native, (3.0 * v_over_u).clamp_min(0).numpy(), atol=1e-5)
    assert native.mean() == pytest.approx(3.0 * float(v_over_u.clamp_min(0).mean()), rel=1e-4)


def test_wrong_checkpoint_kind(tiny_checkpoints):
    with pytest.raises(ValueError, match=r"patchgan.*given as slice_ckpt.*3D generator.*expected a slice model"):
        SurrogatePipeline(tiny_checkpoints["patchgan"], tiny_checkpoints["patchgan"])


def test_wrong_kind_for_fid_encoder_and_path_nn_is_named(tiny_checkpoints):
    from evaluation.score.sources import PathNNSource
    from surrogates.checkpoints.loading import CheckpointError, load_module

    with pytest.raises(CheckpointError, match=r"given as fid_encoder\): a 3D generator.*expected a FID encoder"):
        load_module(tiny_checkpoints["patchgan"], expect="FIDEncoderModule", role="fid_encoder")
    src = PathNNSource("cfd_nn", str(tiny_checkpoints["slice2d"]))
    with pytest.raises(
        CheckpointError, match=r"last.ckpt \(given as path_nn.cfd_nn\): a slice model .*expected a path approximator"
    ):
        src.trajectories(2.0, 10.0, np.zeros((1, 3)), np.ones(3))


@pytest.mark.parametrize(
    "speed, angle, match",
    [
        (50.0, 20.0, r"speed 50 m/s outside the trained 1-4 m/s"),
        (2.0, 170.0, r"angle 170 deg outside the trained 0-40 deg"),
        (-3.0, 20.0, r"speed -3 m/s: expected a positive operating speed"),
        (float("nan"), 20.0, r"expected finite numbers"),
    ],
)
def test_predict_refuses_conditions_outside_training(tiny_checkpoints, speed, angle, match):
    from surrogates.inference.pipeline import ExtrapolationError

    with pytest.raises(ExtrapolationError, match=match):
        predict(speed, angle, tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"])


def test_extrapolation_when_asked_but_never_nan(tiny_checkpoints):
    from surrogates.inference.pipeline import ExtrapolationError

    p = predict(4.5, 45.0, tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], allow_extrapolation=True)
    assert np.isfinite(p.velocity).all()
    with pytest.raises(ExtrapolationError, match="finite"):
        predict(float("nan"), 45.0, tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], allow_extrapolation=True)


def test_unsafe_checkpoint_refused(tmp_path):
    import pickle

    from surrogates.checkpoints.loading import CheckpointError, load_module

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    bad = tmp_path / "evil.ckpt"
    with open(bad, "wb") as fh:
        pickle.dump({"state_dict": Evil()}, fh)
    with pytest.raises(CheckpointError, match="weights_only"):
        load_module(bad)


def test_latent_samples_in_one_batch_match_one_at_a_time(tiny_checkpoints):
    from surrogates.inference.pipeline import SurrogatePipeline

    pipe = SurrogatePipeline(tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], allow_extrapolation=True)
    seeds = [None, 3, 4]
    batch, _ = pipe.predict_many(2.0, 20.0, 32, seeds)
    one = np.stack([pipe.predict(2.0, 20.0, 32, latent_seed=z).velocity for z in seeds])
    assert batch.shape == (3, 32, 32, 32)
    np.testing.assert_allclose(batch, one, rtol=1e-4, atol=1e-4)  # m/s; batched kernels round differently
    assert not np.allclose(batch[1], batch[2])  # different seeds, different fields


def test_bf16_precision_is_opt_in_close_and_its_own_row(tiny_checkpoints):
    """eval.precision=bf16-mixed runs both generators under bf16 autocast: a nearby field, not
    the fp32 one, so its rows never share the fp32 rows' cache entries."""
    from surrogates.inference.settings import InferenceSettings
    from evaluation.score.sources import CheckpointSource

    fp32 = SurrogatePipeline(tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], allow_extrapolation=True)
    bf16 = SurrogatePipeline(
        tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], allow_extrapolation=True, precision="bf16-mixed"
    )
    a, b = fp32.predict(2.0, 20.0).velocity, bf16.predict(2.0, 20.0).velocity
    assert b.dtype == np.float32 and b.shape == a.shape
    assert not np.array_equal(a, b)
    assert np.abs(a - b).mean() < 0.02 * np.abs(a).mean()  # m/s: bf16 keeps 8 mantissa bits
    with pytest.raises(ValueError, match="precision"):
        SurrogatePipeline(tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], precision="fp16")
    s32 = CheckpointSource("p", tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"])
    s16 = CheckpointSource(
        "p", tiny_checkpoints["slice2d"], tiny_checkpoints["patchgan"], InferenceSettings(precision="bf16-mixed")
    )
    assert s16.fingerprint == s32.fingerprint + "-bf16-mixed"
