"""Lightning modules: GAN training orchestration only; the maths lives in networks and losses.
One concept over 300 lines: the GAN training loop shared by the slice and volume models.

Manual optimisation per batch: generator step (adversarial + reconstruction terms), then
discriminator step on ``fake.detach()`` with the lazy R1 penalty every ``r1_every`` batches,
gradients clipped through ``self.clip_gradients``. Hyperparameters are plain dicts (networks and optimisers
as ``_target_`` configs), so a checkpoint alone rebuilds its model and loads with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Any

import lightning as L
import torch
from torch import nn
from torch.nn.attention import SDPBackend, sdpa_kernel
from torchmetrics import MeanSquaredError, MetricCollection
from torchmetrics.image import PeakSignalNoiseRatio, StructuralSimilarityIndexMeasure

from . import losses as Lf
from ..metrics import full_precision
from .averaging import averaged_copy
from ..cpu_kernels.install import install_cpu_kernels
from ..config import instantiate_safe, plain
from .gan_options import DEFAULT_LOSS, check_options  # noqa: F401  (DEFAULT_LOSS: the loss terms and their defaults)
from .perceptual import build_perceptual


class NonFiniteLossError(FloatingPointError):
    """A loss term became NaN or inf; training stops with the step and the term named."""


class GANModule(L.LightningModule):
    """Shared GAN loop; subclasses say how to generate, what the target is and the data dims."""

    dims = 3

    def __init__(
        self,
        generator: dict,
        discriminator: dict,
        optimizer_g: dict | None = None,
        optimizer_d: dict | None = None,
        loss: dict | None = None,
        r1_gamma: float = 1.0,
        r1_every: int = 4,
        gradient_clip_val: float | None = 1.0,
        ema_decay: float | None = None,
        ema_rampup: float | None = None,
        ema_after_hold: bool = False,
        data_range: float = 1.0,
        name: str = "model",
        resolution: int | None = None,
        domain_m: float = 155.0,
        paper_batch_size: int | None = None,
    ):
        super().__init__()
        self.automatic_optimization = False
        loss = check_options(plain(loss or {}), ema_decay, ema_rampup, ema_after_hold, r1_gamma, r1_every)
        self.save_hyperparameters(
            {
                "generator": plain(generator),
                "discriminator": plain(discriminator),
                "optimizer_g": plain(optimizer_g or {"_target_": "torch.optim.Adam", "lr": 2e-4, "betas": [0.0, 0.99]}),
                "optimizer_d": plain(optimizer_d or {"_target_": "torch.optim.Adam", "lr": 2e-4, "betas": [0.0, 0.99]}),
                "loss": loss,
                "r1_gamma": r1_gamma,
                "r1_every": r1_every,
                "gradient_clip_val": gradient_clip_val,
                "ema_decay": ema_decay,
                "ema_rampup": ema_rampup,
                "ema_after_hold": ema_after_hold,
                "data_range": data_range,
                "name": name,
                "resolution": resolution,
                "domain_m": domain_m,
                "paper_batch_size": paper_batch_size,  # read by experiment=paper
            }
        )
        self.generator = instantiate_safe(self.hparams.generator)
        # no adversarial term, no discriminator: it would never train, and would ship as dead weight
        self.discriminator = instantiate_safe(self.hparams.discriminator) if loss["adversarial"] > 0 else None
        self.ema = averaged_copy(
            self.generator, ema_decay, ema_rampup, int(loss["adversarial_hold"]) if ema_after_hold else 0
        )
        self.perceptual = (
            build_perceptual(loss) if loss["perceptual"] > 0 else None
        )  # the backbone loads when fitting starts
        self.perceptual_active = bool(self.perceptual is not None and self.perceptual.active)
        install_cpu_kernels(self)  # float32 CPU inference takes them; training and GPUs never do
        metrics = MetricCollection(
            {
                "mse": MeanSquaredError(),
                "psnr": PeakSignalNoiseRatio(data_range=data_range),
                "ssim": StructuralSimilarityIndexMeasure(data_range=data_range),
            }
        )
        self.val_metrics = metrics.clone(prefix="val/")
        self.batches_seen = 0
        self._val_example: tuple[torch.Tensor, torch.Tensor, float, float] | None = None

    # --- what subclasses define ---------------------------------------------------------------
    def generate(self, batch: dict, z: torch.Tensor | None = None, net: nn.Module | None = None) -> torch.Tensor:
        raise NotImplementedError

    def target(self, batch: dict) -> torch.Tensor:
        raise NotImplementedError

    # --- losses ---------------------------------------------------------------------------------
    def _check_finite(self, terms: dict[str, torch.Tensor]) -> None:
        """Stop on the first NaN or inf among this batch's loss terms, naming it.

        One host sync per batch (a single ``isfinite`` over all terms stacked); a per-term check
        would wait on the device once per term. The batch's steps have run by then, but the run
        stops before any checkpoint could store them.
        """
        vals = torch.stack([v.detach().float().reshape(()) for v in terms.values()])
        if bool(torch.isfinite(vals).all()):
            return
        name, value = next((k, float(v)) for k, v in zip(terms, vals.tolist()) if not math.isfinite(v))
        raise NonFiniteLossError(
            f"{self.hparams.name}: loss term '{name}' is {value} at batch {self.batches_seen} "
            f"(epoch {self.current_epoch}, global step {self.global_step}); stopping. Lower the learning rate "
            f"or loss weight, raise r1_gamma, or check the data for NaN."
        )

    def adversarial_scale(self) -> float:
        """Fraction of the adversarial weight applied at this batch: 0 while held, then a linear
        ramp to 1 (counted in batches, which checkpoints keep, so a resumed run continues it)."""
        w = self.hparams.loss
        step = self.batches_seen - w["adversarial_hold"]
        if step < 0:
            return 0.0
        return 1.0 if w["adversarial_ramp"] <= 0 else min(1.0, (step + 1) / w["adversarial_ramp"])

    def generator_terms(self, fake: torch.Tensor, real: torch.Tensor, batch: dict) -> dict[str, torch.Tensor]:
        w = self.hparams.loss
        terms: dict[str, torch.Tensor] = {}
        if w["adversarial"] > 0 and self.adversarial_scale() > 0:
            terms["adversarial"] = Lf.hinge_g(self.discriminator(fake, batch["speed"], batch["angle"]))
        if w["mse"] > 0:
            terms["mse"] = Lf.mse(fake, real, w["under_weight"], w["over_weight"])
        if w["gmse"] > 0:
            extra = None
            if w["wake_weight"] > 0:
                extra = Lf.wake_masks(
                    batch["angle"], real.shape[-1], w["wake_radius_m"], self.hparams.domain_m, dims=self.dims
                )
            weights = Lf.gmse_weights(
                real, w["gmse_sigma"], w["gmse_gamma"], extra, w["wake_weight"], w["shear_share"], w["shear_threshold"]
            )
            terms["gmse"] = Lf.gmse(fake, real, weights, w["under_weight"], w["over_weight"])
        if w["ssim"] > 0:
            terms["ssim"] = Lf.ssim_loss(fake, real, self.hparams.data_range)
        if w["perceptual"] > 0 and self.perceptual_active:
            terms["perceptual"] = self.perceptual(fake, real)
        return terms

    # --- the loop -------------------------------------------------------------------------------
    def _optimise(self, opt, loss: torch.Tensor) -> None:
        """Backward, step (clipping in :meth:`on_before_optimizer_step`) and untoggle one (already
        toggled) optimiser."""
        opt.zero_grad(set_to_none=True)
        self.manual_backward(loss)
        opt.step()
        self.untoggle_optimizer(opt)

    def on_before_optimizer_step(self, optimizer) -> None:
        # Lightning calls this inside opt.step(), after a 16-mixed GradScaler has unscaled the
        # gradients: clipping before opt.step() would act on gradients up to 65536x too large.
        if self.hparams.gradient_clip_val:
            self.clip_gradients(
                optimizer, gradient_clip_val=self.hparams.gradient_clip_val, gradient_clip_algorithm="norm"
            )

    def grad_scaler(self):
        """The 16-mixed GradScaler Lightning uses, or None (fp32, bf16-mixed)."""
        trainer = self._trainer
        return getattr(getattr(trainer, "precision_plugin", None), "scaler", None) if trainer is not None else None

    def training_step(self, batch: dict, batch_idx: int) -> None:
        opts = self.optimizers()  # one optimiser alone comes back bare, not in a list
        opt_g, opt_d = opts if self.discriminator is not None else (opts, None)
        hp = self.hparams
        real = self.target(batch)

        self.toggle_optimizer(opt_g)
        fake = self.generate(batch)
        terms = self.generator_terms(fake, real, batch)
        scale = self.adversarial_scale() if hp.loss["adversarial"] > 0 else 0.0
        loss_g = sum(hp.loss[k] * (scale if k == "adversarial" else 1.0) * v for k, v in terms.items())
        self._optimise(opt_g, loss_g)
        if self.ema is not None:
            self.ema.update_parameters(self.generator)

        checked = {**terms, "generator_total": loss_g}
        log = {f"train/g_{k}": v.detach() for k, v in terms.items()}
        log["train/g_total"] = loss_g.detach()
        log["train/adversarial_scale"] = torch.tensor(scale)
        if hp.loss["adversarial"] > 0:
            self.toggle_optimizer(opt_d)
            do_r1 = hp.r1_gamma > 0 and self.batches_seen % max(1, hp.r1_every) == 0
            real_in = real.detach().requires_grad_(do_r1)
            # R1 differentiates D's input gradient again; the fused attention kernels have no
            # double backward, so that forward takes the math kernel (memory ~ tokens^2).
            with sdpa_kernel(SDPBackend.MATH) if do_r1 else contextlib.nullcontext():
                real_logits = self.discriminator(real_in, batch["speed"], batch["angle"])
            fake_logits = self.discriminator(fake.detach(), batch["speed"], batch["angle"])
            loss_d = Lf.hinge_d(real_logits, fake_logits)
            checked["discriminator_hinge"] = loss_d
            log["train/d_hinge"] = loss_d.detach()
            log["train/d_gap"], log["train/d_acc"] = Lf.discriminator_stats(real_logits, fake_logits)
            if do_r1:
                # lazy regularisation: scale by the interval so the average strength is r1_gamma / 2
                scaler = self.grad_scaler()
                r1 = Lf.r1_penalty(real_in, real_logits, scaler)
                if scaler is None:  # under a GradScaler an overflow is expected: the step is skipped
                    checked["r1"] = r1
                loss_d = loss_d + 0.5 * hp.r1_gamma * hp.r1_every * r1
                log["train/d_r1"] = r1.detach()
            self._optimise(opt_d, loss_d)
        self._check_finite(checked)
        self.batches_seen += 1
        # step values stay per rank (no all-reduce per step); epoch means are reduced over DDP
        # ranks once, when Lightning computes them at the epoch's end
        n = real.shape[0]
        self.log_dict(
            {f"{k}_step": v for k, v in log.items()}, on_step=True, on_epoch=False, batch_size=n, sync_dist=False
        )
        self.log_dict(
            {f"{k}_epoch": v for k, v in log.items()}, on_step=False, on_epoch=True, batch_size=n, sync_dist=True
        )
        self.log("train/g", loss_g.detach(), prog_bar=True, on_step=True, batch_size=n)

    def on_fit_start(self) -> None:
        # the same seed on every DDP rank would draw the same latent noise on every rank; the data
        # split comes from data.seed and the sampler's own seed, so it stays the same
        if self.trainer.world_size > 1 and self.global_rank > 0:
            torch.manual_seed((torch.initial_seed() + 1_000_003 * self.global_rank) % 2**63)
        dm = getattr(self.trainer, "datamodule", None)
        encoder_record = getattr(self.perceptual, "conditions", None)  # set by train() when it loads the encoder
        if encoder_record is not None and hasattr(dm, "conditions_record"):
            # here the data exist (prepare_data has run): a flow encoder that saw this run's
            # held-out conditions, or another source's fields, would leak them into the loss
            from .perceptual import check_encoder_conditions

            check_encoder_conditions(self.perceptual.path, encoder_record, dm.conditions_record())

    def inference_generator(self) -> nn.Module:
        return self.ema.module if self.ema is not None else self.generator

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        real = self.target(batch)
        z = torch.zeros(real.shape[0], self.generator.latent_dim, device=real.device, dtype=real.dtype)
        fake = self.generate(batch, z=z, net=self.inference_generator()).float()
        with full_precision(real):  # torchmetrics' SSIM filters would run in bf16/fp16 under autocast
            self.val_metrics.update(fake, real.float())
        if batch_idx == 0:
            self._val_example = (
                fake[0].detach().cpu(),
                real[0].detach().cpu(),
                float(batch["speed"][0]),
                float(batch["angle"][0]),
            )

    def on_validation_epoch_end(self) -> None:
        out = self.val_metrics.compute()
        self.log_dict(out, prog_bar=True, sync_dist=True)
        self.val_metrics.reset()
        if self._val_example is not None and not self.trainer.sanity_checking:
            # trainer.log_dir is a collective (a broadcast from rank zero): every rank asks
            root = Path(self.trainer.log_dir or self.trainer.default_root_dir)
            if self.trainer.is_global_zero:
                self._write_slice_png(root, *self._val_example)
        self._val_example = None

    def _write_slice_png(self, root: Path, fake: torch.Tensor, real: torch.Tensor, speed: float, angle: float) -> None:
        from ..plots import slice_comparison_figure

        path = root / "val_slices" / f"epoch_{self.current_epoch:04d}.png"
        fig = slice_comparison_figure(
            fake.numpy(),
            real.numpy(),
            f"{self.hparams.name}, U = {speed:.2f} m/s, theta = {angle:.0f} deg, epoch {self.current_epoch}",
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=80)
        for logger in self.loggers:
            exp = getattr(logger, "experiment", None)
            if hasattr(exp, "add_figure"):
                exp.add_figure("val/slices", fig, global_step=self.global_step)
        import matplotlib.pyplot as plt

        plt.close(fig)

    def configure_optimizers(self):
        hp = self.hparams
        opt_g = instantiate_safe(hp.optimizer_g, partial=True)(self.generator.parameters())
        if self.discriminator is None:
            return opt_g
        opt_d = instantiate_safe(hp.optimizer_d, partial=True)(self.discriminator.parameters())
        return [opt_g, opt_d]

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["module_class"] = type(self).__name__
        checkpoint["batches_seen"] = self.batches_seen
        checkpoint["perceptual_active"] = self.perceptual_active  # conditions and run config: callbacks.Provenance
        checkpoint["perceptual"] = (
            self.perceptual.describe() if self.perceptual is not None else {"backbone": None, "active": False}
        )

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        self.batches_seen = int(checkpoint.get("batches_seen", 0))

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        """As ``nn.Module``'s; a model without an adversarial term drops the untrained
        discriminator weights that checkpoints written before it had no discriminator carry."""
        if self.discriminator is None:
            state_dict = {k: v for k, v in state_dict.items() if not k.startswith("discriminator.")}
        return super().load_state_dict(state_dict, strict=strict, assign=assign)


class SliceGAN(GANModule):
    """Slice model: (U, theta) -> the two axis planes, (B, 2, R, R)."""

    dims = 2

    def generate(self, batch, z=None, net=None):
        net = net or self.generator
        return net(batch["speed"], batch["angle"], z)

    def target(self, batch):
        return torch.cat([batch["horizontal"], batch["vertical"]], 1)


class VolumeGAN(GANModule):
    """3D model: (slices, U, theta) -> volume (B, 1, R, R, R); trained on the true slices."""

    dims = 3

    def generate(self, batch, z=None, net=None):
        net = net or self.generator
        return net(batch["horizontal"], batch["vertical"], batch["speed"], batch["angle"], z)

    def target(self, batch):
        return batch["volume"]
