import pytest
import torch
from torch.utils.data import DataLoader

from surrogates.checkpoints.loading import load_module, read_checkpoint
from surrogates.models.gan import NonFiniteLossError
from surrogates.training.fit import train
from tests.conftest import run_checkpoint
from tests.hydra_utils import compose_cfg


def overrides(small_dataset, tmp_path, model, *extra):
    return [
        f"model={model}",
        "data.resolution=32",
        f"data.path={small_dataset}",
        "data.build_if_missing=false",
        "data.batch_size=2",
        f"paths.root_dir={tmp_path}",
        *extra,
    ]


@pytest.mark.parametrize("model", ["slice2d", "patchgan", "gan2d3d_sa"])
def test_fast_dev_run(small_dataset, tmp_path, model):
    cfg = compose_cfg(overrides=overrides(small_dataset, tmp_path, model, "debug=fdr"))
    metrics, objs = train(cfg)
    assert objs["trainer"].global_step == 2  # one batch: a G step and a D step
    assert {"val/mse", "val/psnr", "val/ssim"} <= set(metrics)
    assert all(torch.isfinite(torch.tensor(v)) for v in metrics.values())


def test_checkpoint_rebuilds_model_and_resume_continues(small_dataset, tmp_path):
    ov = overrides(
        small_dataset,
        tmp_path,
        "patchgan",
        "trainer.max_epochs=1",
        "trainer.limit_train_batches=2",
        "trainer.limit_val_batches=1",
    )
    _, objs = train(compose_cfg(overrides=ov))
    ckpt = run_checkpoint(tmp_path, "patchgan")
    assert "outputs/train/patchgan" in str(ckpt) and not (tmp_path / "checkpoints").exists()
    assert ckpt.exists()
    first = read_checkpoint(ckpt)  # weights_only=True
    assert first["global_step"] == 4 and first["batches_seen"] == 2
    module = load_module(ckpt)  # the checkpoint alone rebuilds the model
    sd = objs["model"].state_dict()
    assert all(torch.equal(module.state_dict()[k], sd[k]) for k in sd)
    png = list(tmp_path.rglob("val_slices/epoch_0000.png"))
    assert png, "validation slice PNG missing"

    _, objs2 = train(
        compose_cfg(
            overrides=ov[:-3]
            + [
                "trainer.max_epochs=2",
                "trainer.limit_train_batches=2",
                "trainer.limit_val_batches=1",
                f"ckpt_path={ckpt}",
            ]
        )
    )
    assert objs2["trainer"].global_step == 8
    assert objs2["model"].batches_seen == 4


def test_progress_bar_off_drops_the_bar_callback(small_dataset, tmp_path):
    from lightning.pytorch.callbacks import ProgressBar

    cfg = compose_cfg(
        overrides=overrides(small_dataset, tmp_path, "patchgan", "debug=fdr", "trainer.enable_progress_bar=false")
    )
    _, objs = train(cfg)
    assert objs["trainer"].global_step == 2
    assert not any(isinstance(c, ProgressBar) for c in objs["trainer"].callbacks)


def test_bf16_mixed_on_cpu(small_dataset, tmp_path):
    cfg = compose_cfg(
        overrides=overrides(small_dataset, tmp_path, "patchgan", "debug=fdr", "trainer.precision=bf16-mixed")
    )
    metrics, _ = train(cfg)
    assert torch.isfinite(torch.tensor(metrics["val/mse"]))


def test_nan_loss_stops_with_message(small_dataset, tmp_path):
    import lightning as L
    from hydra.utils import instantiate

    cfg = compose_cfg(overrides=overrides(small_dataset, tmp_path, "patchgan"))
    model = instantiate(cfg.model)
    R = 32
    vol = torch.ones(2, 1, R, R, R)
    vol[0, 0, 3, 3, 3] = float("nan")
    batch = {
        "volume": vol,
        "horizontal": torch.ones(2, 1, R, R),
        "vertical": torch.ones(2, 1, R, R),
        "speed": torch.tensor([1.0, 2.0]),
        "angle": torch.tensor([0.0, 20.0]),
    }
    loader = DataLoader([batch], batch_size=None)
    trainer = L.Trainer(
        max_epochs=1, logger=False, enable_checkpointing=False, enable_progress_bar=False, accelerator="cpu"
    )
    with pytest.raises(NonFiniteLossError, match=r"loss term 'mse' is nan at batch 0"):
        trainer.fit(model, train_dataloaders=loader)


def test_ema_generator_used_for_validation(small_dataset, tmp_path):
    cfg = compose_cfg(overrides=overrides(small_dataset, tmp_path, "patchgan", "debug=fdr", "model.ema_decay=0.9"))
    _, objs = train(cfg)
    m = objs["model"]
    assert m.ema is not None and m.inference_generator() is m.ema.module
    assert int(m.ema.n_averaged) == 1
    assert not any(p.requires_grad for p in m.ema.parameters())  # no gradients, no DDP sync


def test_ema_average_follows_the_ramped_half_life():
    from torch.optim.swa_utils import AveragedModel

    from surrogates.models.averaging import ema_multi_avg_fn

    net = torch.nn.Linear(1, 1, bias=False)
    torch.nn.init.zeros_(net.weight)
    ema = AveragedModel(net, multi_avg_fn=ema_multi_avg_fn(0.99, rampup=0.5))
    ema.update_parameters(net)  # first call copies
    expected = 0.0
    half_life = torch.log(torch.tensor(0.5)) / torch.log(torch.tensor(0.99))
    for n in range(1, 200):
        with torch.no_grad():
            net.weight.fill_(float(n))
        h = min(0.5 * n, float(half_life))
        beta = 0.5 ** (1.0 / h)
        expected = beta * expected + (1 - beta) * n
        ema.update_parameters(net)
    assert float(ema.module.weight) == pytest.approx(expected, rel=1e-4)


def test_ema_start_copies_the_weights_then_ramps_from_it():
    from torch.optim.swa_utils import AveragedModel

    from surrogates.models.averaging import ema_multi_avg_fn

    half_life = float(torch.log(torch.tensor(0.5)) / torch.log(torch.tensor(0.99)))
    for rampup in (0.5, None):
        net = torch.nn.Linear(1, 1, bias=False)
        ema = AveragedModel(net, multi_avg_fn=ema_multi_avg_fn(0.99, rampup=rampup, start=5))
        expected = 0.0
        for n in range(0, 40):
            with torch.no_grad():
                net.weight.fill_(float(n))
            ema.update_parameters(net)
            if n <= 5:
                expected = float(n)  # until the start the average is the weights themselves
                assert float(ema.module.weight) == n
            else:
                beta = 0.5 ** (1.0 / min(rampup * (n - 5), half_life)) if rampup else 0.99
                expected = beta * expected + (1 - beta) * n
        assert float(ema.module.weight) == pytest.approx(expected, rel=1e-5)
        assert float(ema.module.weight) < 39 - 1  # it averages after the start


@pytest.mark.parametrize("after_hold", [True, False])
def test_ema_after_hold_is_the_generator_until_the_adversarial_term(small_dataset, tmp_path, after_hold):
    ov = overrides(
        small_dataset,
        tmp_path,
        "patchgan",
        "trainer.max_epochs=1",
        "trainer.limit_train_batches=3",
        "trainer.limit_val_batches=1",
        "model.loss.adversarial_hold=2",
        "model.ema_decay=0.9",
        f"model.ema_after_hold={str(after_hold).lower()}",
    )
    _, objs = train(compose_cfg(overrides=ov))
    m = objs["model"]
    assert int(m.ema.n_averaged) == 3 and m.batches_seen == 3
    same = all(torch.equal(a, b) for a, b in zip(m.ema.module.parameters(), m.generator.parameters()))
    # batches 0-1 held, batch 2 the first adversarial one: an average started there is a copy
    assert same is after_hold
    assert m.hparams.ema_after_hold is after_hold
    with pytest.raises(ValueError, match=r"model.ema_after_hold='yes': expected true or false"):
        type(m)(**{**m.hparams, "ema_after_hold": "yes"})


def test_adversarial_warmup_holds_then_ramps_and_resumes(small_dataset, tmp_path):
    """Content losses alone for `adversarial_hold` batches, then a linear ramp; the count lives in
    the checkpoint, so a resumed run continues the ramp where it stopped."""
    ov = overrides(
        small_dataset,
        tmp_path,
        "patchgan",
        "trainer.max_epochs=1",
        "trainer.limit_train_batches=2",
        "trainer.limit_val_batches=1",
        "model.loss.adversarial_hold=2",
        "model.loss.adversarial_ramp=4",
    )
    metrics, objs = train(compose_cfg(overrides=ov))
    m = objs["model"]
    # two held batches: the generator never asked the discriminator, which still trained
    assert "train/g_adversarial_epoch" not in metrics and float(metrics["train/adversarial_scale_epoch"]) == 0.0
    assert "train/d_hinge_epoch" in metrics and objs["trainer"].global_step == 4
    scales = []
    for seen in range(1, 8):
        m.batches_seen = seen
        scales.append(m.adversarial_scale())
    assert scales == [0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0]

    ckpt = run_checkpoint(tmp_path, "patchgan")
    _, objs2 = train(compose_cfg(overrides=ov[:3] + ov[4:] + ["trainer.max_epochs=2", f"ckpt_path={ckpt}"]))
    m2 = objs2["model"]
    assert m2.batches_seen == 4
    logged = objs2["trainer"].callback_metrics
    assert float(logged["train/adversarial_scale_epoch"]) == pytest.approx((0.25 + 0.5) / 2)
    assert "train/g_adversarial_epoch" in logged


def test_adversarial_warmup_rejects_negative_counts(small_dataset, tmp_path):
    from hydra.errors import InstantiationException

    with pytest.raises(InstantiationException, match=r"model.loss.adversarial_hold=-1: expected a finite number >= 0"):
        train(
            compose_cfg(
                overrides=overrides(small_dataset, tmp_path, "patchgan", "debug=fdr", "model.loss.adversarial_hold=-1")
            )
        )


class _GradNormAfterStep:
    """Callback recording D's gradient norm after its step (unscaled, clipped)."""

    def __new__(cls):
        import lightning as L

        class _Rec(L.Callback):
            norms: list = []

            def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
                g = [p.grad for p in pl_module.discriminator.parameters() if p.grad is not None]
                self.norms.append(
                    float(torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(x.float()) for x in g])))
                )

        return _Rec()


def test_16_mixed_clips_unscaled_gradients(small_dataset, tmp_path):
    """With a GradScaler (scale 65536), clipping before the scaler unscales would leave D's
    gradients at ~1/65536 of the clip; clipped after unscaling they sit at the clip value.
    Lightning swaps 16-mixed for bf16 on a CPU, so the fp16 plugin is given explicitly."""
    import lightning as L
    from hydra.utils import instantiate
    from lightning.pytorch.plugins.precision import MixedPrecision

    cfg = compose_cfg(overrides=overrides(small_dataset, tmp_path, "patchgan", "model.gradient_clip_val=0.01"))
    model, dm = instantiate(cfg.model), instantiate(cfg.data)
    rec = _GradNormAfterStep()
    plugin = MixedPrecision("16-mixed", "cpu", scaler=torch.amp.GradScaler("cpu"))
    trainer = L.Trainer(
        accelerator="cpu",
        max_epochs=1,
        limit_train_batches=2,
        limit_val_batches=0,
        plugins=[plugin],
        callbacks=[rec],
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
    )
    trainer.fit(model, datamodule=dm)
    assert model.grad_scaler() is plugin.scaler and plugin.scaler.get_scale() > 1
    assert len(rec.norms) == 2
    for n in rec.norms:
        assert n == pytest.approx(0.01, rel=0.05)


@pytest.mark.parametrize("model", ["slice2d", "fid_encoder"])
def test_every_module_records_its_provenance(small_dataset, tmp_path, model):
    cfg = compose_cfg(
        overrides=overrides(
            small_dataset,
            tmp_path,
            model,
            "trainer.max_epochs=1",
            "trainer.limit_train_batches=1",
            "trainer.limit_val_batches=1",
            "~logger",
        )
    )
    train(cfg)
    ck = read_checkpoint(run_checkpoint(tmp_path, model))
    assert ck["module_class"] in ("SliceGAN", "FIDEncoderModule")
    n = len(ck["conditions"]["train"]) + len(ck["conditions"]["val"]) + len(ck["conditions"]["test"])
    assert n == 12 and ck["conditions"]["source"].startswith("synthetic")
    assert ck["run_config"]["model"]["name"] == model
    assert "CPU" in ck["hardware"] or "GPU" in ck["hardware"] or " x " in ck["hardware"]


def test_model_card_states_the_warmup_and_the_late_average():
    from surrogates.checkpoints.card import card_text

    hp = {
        "name": "patchgan_warmup",
        "ema_decay": 0.993,
        "ema_rampup": 0.25,
        "ema_after_hold": True,
        "loss": {"adversarial_hold": 330, "adversarial_ramp": 330},
    }
    ck = {"hyper_parameters": hp, "module_class": "VolumeGAN", "epoch": 11, "global_step": 2640, "batches_seen": 1320}
    text = card_text(ck, 4_390_000, "model.ckpt", 17_700_000, "ab" * 32, None, None, [])
    assert "(decay 0.993, rampup 0.25, from the end of the adversarial hold)" in text
    assert "the content losses alone for 330 batches, then the adversarial weight rising linearly over 330" in text
    plain = card_text(
        {
            **ck,
            "hyper_parameters": {**hp, "ema_after_hold": False, "loss": {"adversarial_hold": 0, "adversarial_ramp": 0}},
        },
        4_390_000,
        "model.ckpt",
        17_700_000,
        "ab" * 32,
        None,
        None,
        [],
    )
    assert "adversarial hold" not in plain and "Adversarial warm-up" not in plain
