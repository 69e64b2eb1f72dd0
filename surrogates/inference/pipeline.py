"""The hierarchical inference pipeline (paper section 5):

(U, theta) -> slice model -> horizontal and vertical planes -> 3D generator -> volume (v / U)
-> times U -> m/s -> trilinear resize to the planning grid.

3D models are trained on true slices and, here, fed the slice model's slices, as in the paper.
The latent is zero (the generator's mode) unless a latent seed is given, so a prediction is
deterministic either way.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..checkpoints.loading import load_module
from ..cpu_kernels.upsampling import resize_trilinear
from ..data.slices import impose_axis_slices
from ..symmetry import mirror_average, symmetry_names


@dataclass
class Prediction:
    """velocity: (R, R, R) float32 m/s, >= 0; seconds of each stage (wall, synchronised on GPU)."""

    velocity: np.ndarray
    slice_seconds: float
    volume_seconds: float
    resize_seconds: float

    @property
    def total_seconds(self) -> float:
        return self.slice_seconds + self.volume_seconds + self.resize_seconds


PRECISIONS = ("32", "bf16-mixed")


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


class ExtrapolationError(ValueError):
    """A condition outside the range the checkpoints were trained on (or not a number)."""


@dataclass(frozen=True)
class TrainingRange:
    """Speeds (m/s) and heading angles (deg) the pipeline's checkpoints were trained on."""

    speed: tuple[float, float]
    angle: tuple[float, float]

    @classmethod
    def of(cls, *ckpts: str | Path) -> "TrainingRange | None":
        from ..checkpoints.loading import CheckpointError, checkpoint_conditions

        lo_s, hi_s, lo_a, hi_a = [], [], [], []
        for c in ckpts:
            try:
                rec = checkpoint_conditions(c)
            except CheckpointError:
                return None
            pairs = np.asarray(rec["train"], float).reshape(-1, 2)
            if not len(pairs):
                return None
            lo_s.append(pairs[:, 0].min())
            hi_s.append(pairs[:, 0].max())
            lo_a.append(pairs[:, 1].min())
            hi_a.append(pairs[:, 1].max())
        # the pipeline is trustworthy only where every stage was trained
        return cls((max(lo_s), min(hi_s)), (max(lo_a), min(hi_a)))

    def check(self, speed: float, angle: float, where: str = "") -> None:
        (s0, s1), (a0, a1) = self.speed, self.angle
        out = []
        if not s0 - 1e-6 <= speed <= s1 + 1e-6:
            out.append(f"speed {speed:g} m/s outside the trained {s0:g}-{s1:g} m/s")
        if not a0 - 1e-6 <= angle <= a1 + 1e-6:
            out.append(f"angle {angle:g} deg outside the trained {a0:g}-{a1:g} deg")
        if out:
            raise ExtrapolationError(
                f"{where}: " + " and ".join(out) + "; pass allow_extrapolation=True to predict there anyway"
            )


MAX_SPEED = 100.0  # m/s: 20x the fastest condition of any dataset here


class SurrogatePipeline:
    """Slice model + 3D generator loaded once; call :meth:`predict` per condition.

    ``predict`` refuses NaN or infinite inputs always, negative speeds always, and conditions
    outside the checkpoints' training range (from their conditions record) unless
    ``allow_extrapolation=True``.
    """

    def __init__(
        self,
        slice_ckpt: str | Path,
        volume_ckpt: str | Path,
        device: str | torch.device = "cpu",
        allow_extrapolation: bool = False,
        precision: str = "32",
        role: str = "ckpt",
        impose_slices: bool = False,
        symmetry=(),
    ):
        from ..checkpoints.loading import check_kind

        if precision not in PRECISIONS:
            raise ValueError(f"precision: expected one of {PRECISIONS}, got {precision!r}")
        # "bf16-mixed": both generators under bf16 autocast (2.4-2.7x faster prediction on this
        # CPU with AMX at 64^3; fields differ from fp32 by 0.0015 v / U on average, 0.19 at most):
        # opt-in only (docs/evaluation.md)
        self.precision = precision
        # the volume's axis planes set to the slice model's (surrogates.data.slices.
        # impose_axis_slices): the slice model predicts them at its own, full resolution, while
        # a grown generator reads them at its base one and blurs a wake thinner than its voxels
        self.impose_slices = bool(impose_slices)
        # mirror planes of the flow averaged into the volume (surrogates.symmetry), after the planes
        self.symmetry = symmetry_names(symmetry)
        self.device = torch.device(device)
        self.slice_module = _cached_module(str(slice_ckpt))
        self.volume_module = _cached_module(str(volume_ckpt))
        check_kind(slice_ckpt, type(self.slice_module).__name__, "SliceGAN", "slice_ckpt")
        check_kind(volume_ckpt, type(self.volume_module).__name__, "VolumeGAN", role)
        self.allow_extrapolation = bool(allow_extrapolation)
        self._ckpts = (str(slice_ckpt), str(volume_ckpt))
        self._where = f"{Path(volume_ckpt).name} with {Path(slice_ckpt).name}"
        nets = (self.slice_module.inference_generator(), self.volume_module.inference_generator())
        if self.device.type != "cpu":
            # the modules are cached per file and shared: move copies, never the cached ones; and
            # no TF32, so a GPU prediction is the fp32 one up to summation order
            import copy

            nets = tuple(copy.deepcopy(n) for n in nets)
            torch.backends.cuda.matmul.allow_tf32 = False
            torch.backends.cudnn.allow_tf32 = False
        self.slice_net, self.volume_net = (n.to(self.device).eval() for n in nets)
        self.resolution = int(self.volume_net.resolution)
        slice_res = int(getattr(self.slice_net, "resolution", self.resolution))
        if self.impose_slices and slice_res < self.resolution:
            # upsampled planes would replace the volume's own detail with a blur of coarser ones
            raise ValueError(
                f"{volume_ckpt} with {slice_ckpt}: impose_slices: the slice model's planes are "
                f"{slice_res}^2, coarser than the {self.resolution}^3 volume; "
                f"expected a slice model at >= {self.resolution} (eval.impose_slices=false for this pair)"
            )
        self.name = self.volume_module.hparams.name

    def check_condition(self, speed: float, angle: float) -> None:
        for name, v in (("speed", speed), ("angle", angle)):
            if isinstance(v, (bool, np.bool_, str, bytes)) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ExtrapolationError(
                    f"{self._where}: {name} {v!r}: expected one number (m/s for speed, degrees for "
                    "angle); call predict once per condition"
                )
        if not (np.isfinite(speed) and np.isfinite(angle)):
            raise ExtrapolationError(
                f"{self._where}: speed {speed!r} m/s, angle {angle!r} deg: expected finite numbers"
            )
        if speed <= 0:
            raise ExtrapolationError(f"{self._where}: speed {speed:g} m/s: expected a positive operating speed")
        if speed > MAX_SPEED or abs(angle) > 180:  # extrapolation has limits: beyond them the maths overflows
            raise ExtrapolationError(
                f"{self._where}: speed {speed:g} m/s, angle {angle:g} deg: expected at most "
                f"{MAX_SPEED:g} m/s and |angle| <= 180 deg, even extrapolating"
            )
        if not self.allow_extrapolation:
            rng = _training_range(*self._ckpts)
            if rng is not None:
                rng.check(float(speed), float(angle), self._where)

    def predict(
        self, speed: float, angle: float, resolution: int | None = None, latent_seed: int | None = None
    ) -> Prediction:
        """The field at (``speed`` m/s, ``angle`` deg), (R, R, R) m/s at ``resolution`` (the
        model's own when None). ``latent_seed``: None uses the zero latent (the generator's
        mode, deterministic); an int draws both generators' z ~ N(0, I) from that seed."""
        fields, times = self.predict_many(speed, angle, resolution, [latent_seed])
        return Prediction(fields[0], *times)

    @torch.no_grad()
    def predict_many(
        self, speed: float, angle: float, resolution: int | None = None, latent_seeds=(None,)
    ) -> tuple[np.ndarray, tuple[float, float, float]]:
        """K fields of one condition in one batched call of each generator, one per entry of
        ``latent_seeds`` (as :meth:`predict`): (K, R, R, R) m/s float32 and the (slice, volume,
        resize) seconds of the whole batch."""
        self.check_condition(speed, angle)
        if resolution is not None and (
            isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 2
        ):
            raise ValueError(
                f"{self._where}: resolution {resolution!r}: expected a whole number of voxels per "
                "edge >= 2 (e.g. 64 or 128), or None for the model's own"
            )
        seeds = list(latent_seeds)
        if not seeds:
            raise ValueError(f"{self._where}: latent_seeds: expected at least one entry (None: the zero latent)")
        K = len(seeds)
        speed, angle = float(speed), float(angle)
        dev = self.device
        s = torch.full((K,), speed, device=dev)
        a = torch.full((K,), angle, device=dev)
        # each seed draws its slice latent, then its volume latent, as a single prediction would
        zs, zv = [], []
        for seed in seeds:
            if seed is None:
                zs.append(torch.zeros(1, self.slice_net.latent_dim))
                zv.append(torch.zeros(1, self.volume_net.latent_dim))
            else:
                gen = torch.Generator().manual_seed(int(seed))
                zs.append(torch.randn(1, self.slice_net.latent_dim, generator=gen))
                zv.append(torch.randn(1, self.volume_net.latent_dim, generator=gen))
        z_slice, z_volume = torch.cat(zs).to(dev), torch.cat(zv).to(dev)
        _sync(dev)
        t0 = time.perf_counter()
        with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=self.precision == "bf16-mixed"):
            slice_planes = self.slice_net(s, a, z_slice).float()
        planes = slice_planes
        # a grown generator reads its planes at its base resolution (surrogates.networks.grown)
        plane_res = int(getattr(self.volume_net, "slice_resolution", self.resolution))
        if planes.shape[-1] != plane_res:
            planes = F.interpolate(planes, size=(plane_res,) * 2, mode="bilinear", align_corners=False)
        _sync(dev)
        t1 = time.perf_counter()
        with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=self.precision == "bf16-mixed"):
            vol = self.volume_net(planes[:, :1], planes[:, 1:], s, a, z_volume).float()
        if self.impose_slices:
            full = (
                slice_planes
                if slice_planes.shape[-1] == vol.shape[-1]
                else F.interpolate(slice_planes, size=vol.shape[-2:], mode="bilinear", align_corners=False)
            )
            vol = impose_axis_slices(vol, full[:, :1], full[:, 1:])
        vol = mirror_average(vol, angle, self.symmetry)
        vol = (vol * speed).clamp_min(0.0)
        _sync(dev)
        t2 = time.perf_counter()
        if resolution is not None and int(resolution) != vol.shape[-1]:
            vol = resize_trilinear(vol, int(resolution))
        out = vol[:, 0].float().cpu().numpy()
        t3 = time.perf_counter()
        return out, (t1 - t0, t2 - t1, t3 - t2)


@functools.lru_cache(maxsize=16)
def _training_range(slice_ckpt: str, volume_ckpt: str) -> TrainingRange | None:
    return TrainingRange.of(slice_ckpt, volume_ckpt)


@functools.lru_cache(maxsize=16)
def _cached_module(path: str):
    return load_module(path)


def predict(
    speed: float,
    angle: float,
    slice_ckpt: str | Path,
    volume_ckpt: str | Path,
    resolution: int | None = None,
    device: str = "cpu",
    allow_extrapolation: bool = False,
) -> Prediction:
    """One condition through the full pipeline: velocity (R, R, R) float32 m/s plus its timing.
    Raises :class:`ExtrapolationError` outside the training range unless ``allow_extrapolation``."""
    return SurrogatePipeline(slice_ckpt, volume_ckpt, device, allow_extrapolation).predict(speed, angle, resolution)
