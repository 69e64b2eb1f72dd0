"""``InferenceSettings``: how a field row runs its surrogate, in one frozen value.

The device, the precision, the slice planes imposed on the volume, the mirror planes averaged in
and the CPU kernel switch decide a row's fields: this class gives their cache-key suffix (so two
settings never share a cached field), their description in the report, and the pipeline they
build, and the command-line flags of ``python -m surrogates.inference``. A new inference option
touches this class, its test, conf/evaluate.yaml (evaluation.score.options reads it) and the
pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass

from .pipeline import PRECISIONS
from ..symmetry import symmetry_names


@dataclass(frozen=True)
class InferenceSettings:
    """``device`` (cpu, cuda, cuda:N), ``precision`` ("32" or bf16-mixed: the generators under
    autocast), ``impose_slices`` (the volume's axis planes set to the slice model's),
    ``symmetry`` (mirror planes averaged into the volume: z, y), ``cpu_kernels`` (the numba /
    oneDNN kernels; None: the process's setting, surrogates.cpu_kernels)."""

    device: str = "cpu"
    precision: str = "32"
    impose_slices: bool = False
    symmetry: tuple[str, ...] = ()
    cpu_kernels: bool | None = None

    def __post_init__(self) -> None:
        if str(self.precision) not in PRECISIONS:
            raise ValueError(f'eval.precision={self.precision!r}: expected "32" or bf16-mixed')
        if not isinstance(self.impose_slices, bool):
            raise ValueError(f"eval.impose_slices={self.impose_slices!r}: expected true or false")
        object.__setattr__(self, "symmetry", symmetry_names(self.symmetry, "eval.symmetry"))
        object.__setattr__(self, "device", str(self.device))
        object.__setattr__(self, "precision", str(self.precision))

    def kernels_on(self) -> bool:
        if self.cpu_kernels is not None:
            return self.cpu_kernels
        from surrogates.cpu_kernels import enabled

        return enabled()

    def cache_suffix(self) -> str:
        """Appended to a row's checkpoint hash; the defaults add nothing, so CPU fp32 keys stay
        as they always were. A GPU's kernels, bf16, plain torch, imposed planes and mirrors each
        give other low bits or other fields."""
        return (
            ("" if self.device == "cpu" else f"-{self.device.replace(':', '')}-fp32")
            + ("" if self.precision == "32" else f"-{self.precision}")
            + ("" if self.kernels_on() else "-plain-torch")
            + ("-slices" if self.impose_slices else "")
            + "".join(f"-mirror{n}" for n in self.symmetry)
        )

    def changes(self) -> list[str]:
        """What these settings do to a row's field, in the report's words (the mirror planes apart:
        the report says at which conditions each one held)."""
        return ([f"the generators under {self.precision} autocast"] if self.precision != "32" else []) + (
            ["each volume's axis planes set to its slice model's (eval.impose_slices)"] if self.impose_slices else []
        )

    def as_record(self) -> dict:
        """What the report's context and run.json say of the settings."""
        return {
            "precision": self.precision,
            "impose_slices": self.impose_slices,
            "symmetry": self.symmetry,
            "changes": self.changes(),
        }

    @staticmethod
    def add_flags(parser) -> None:
        """The settings as flags of an ``argparse`` parser (``--impose-slices``, ``--symmetry z,y``,
        ``--precision``, ``--device``); :meth:`from_flags` reads them back."""
        parser.add_argument(
            "--impose-slices", action="store_true", help="the volume's axis planes set to the slice model's"
        )
        parser.add_argument("--symmetry", default="", help="mirror planes averaged in, comma-separated: z, y or z,y")
        parser.add_argument("--precision", default="32", choices=sorted(PRECISIONS))
        parser.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")

    @classmethod
    def from_flags(cls, args) -> "InferenceSettings":
        mirrors = [m.strip() for m in args.symmetry.split(",") if m.strip()]
        return cls(args.device, args.precision, args.impose_slices, symmetry_names(mirrors, "--symmetry"))

    def pipeline(self, slice_ckpt: str, volume_ckpt: str, role: str = "ckpt"):
        """The :class:`surrogates.inference.pipeline.SurrogatePipeline` of these settings; held-out ranges
        are the point of an evaluation, so it extrapolates (the split labels say where)."""
        from surrogates.inference.pipeline import SurrogatePipeline

        return SurrogatePipeline(
            slice_ckpt,
            volume_ckpt,
            self.device,
            allow_extrapolation=True,
            precision=self.precision,
            role=role,
            impose_slices=self.impose_slices,
            symmetry=self.symmetry,
        )
