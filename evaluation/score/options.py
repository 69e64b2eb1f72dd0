"""``EvalOptions``: the ``eval`` block of conf/evaluate.yaml, read and checked once.

Every value comes from the config (conf/evaluate.yaml holds the defaults, nowhere else does);
a missing key, a wrong type or an out-of-range count is refused here, by name, before anything
is loaded. The device and precision are resolved against the machine by :meth:`resolved`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from surrogates.checkpoints.run_settings import RunSettings

from surrogates.inference.settings import InferenceSettings

# loops or arrays of that length: bounded, and said
COUNT_LIMITS = {
    "n_starts": (1, 10_000, "start positions per condition"),
    "tie_break_samples": (0, 100, "random tie-breaks of current; 0 drops the noise-floor table and rule"),
    "n_jobs": (1, 256, "worker processes"),
    "timing_repeats": (1, 1000, "repeats of the timing runs"),
    "bootstrap": (0, 100_000, "bootstrap resamples"),
    "seed": (0, 2**32 - 1, "the starts' random seed"),
}
CONDITION_SETS = ("test", "train", "val", "all")


@dataclass(frozen=True)
class EvalOptions:
    """What an evaluation run is asked to do (conf/evaluate.yaml ``eval``, documented there)."""

    run_name: str
    run_dir: str
    speeds: str | None
    angles: str | None
    n_starts: int
    seed: int
    conditions: str
    compare_train: bool
    compare_split: str
    compare_max: int | None
    bootstrap: int
    tie_break_samples: int
    wake_radius_m: float
    data_range: float
    lpips_net: str
    paper_heuristic: bool
    n_jobs: int
    shard: str | None
    progress: bool
    device: str
    precision: str
    impose_slices: bool | None  # None: each checkpoint's own (its inference.json), else false
    symmetry: tuple[str, ...] | None  # None: each checkpoint's own, else no mirror planes
    cpu_kernels: bool
    timing_repeats: int
    speed_edges: tuple[float, ...] | None
    angle_edges: tuple[float, ...] | None
    examples: tuple[tuple[float, float], ...]

    @classmethod
    def from_config(cls, ev: Any) -> EvalOptions:
        """Read and check ``cfg.eval`` (a DictConfig or a mapping); ValueError naming the key."""
        from omegaconf import DictConfig, ListConfig, OmegaConf

        raw = OmegaConf.to_container(ev, resolve=True) if isinstance(ev, (DictConfig, ListConfig)) else dict(ev)
        missing = [f.name for f in fields(cls) if f.name not in raw]
        if missing:
            raise ValueError(f"eval.{missing[0]}: missing; expected the key of conf/evaluate.yaml (eval block)")
        v = {f.name: raw[f.name] for f in fields(cls)}
        for key, (lo, hi, what) in COUNT_LIMITS.items():
            v[key] = _whole(v[key], key, lo, what)
            if v[key] > hi:
                raise ValueError(f"eval.{key}={v[key]!r}: at most {hi}")
        for key in ("wake_radius_m", "data_range"):
            x = v[key]
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0:
                raise ValueError(f"eval.{key}={x!r}: expected a positive number")
            v[key] = float(x)
        for key, what in (
            ("compare_train", "also score the comparison set"),
            ("paper_heuristic", "the paper's mean-drag A*"),
            ("progress", "progress bars"),
            (
                "impose_slices",
                "the volume's axis planes set to the slice model's (true) or its own (false); "
                "null: the checkpoint's inference.json",
            ),
            ("cpu_kernels", "the CPU inference kernels (true) or plain torch (false)"),
        ):
            if not isinstance(v[key], bool) and not (key == "impose_slices" and v[key] is None):
                raise ValueError(f"eval.{key}={v[key]!r}: expected true or false ({what})")
        if str(v["precision"]) not in ("32", "bf16-mixed"):
            raise ValueError(f'eval.precision={v["precision"]!r}: expected "32" or bf16-mixed')
        v["precision"] = str(v["precision"])
        if v["conditions"] not in CONDITION_SETS:
            raise ValueError(f"eval.conditions={v['conditions']!r}: expected one of {', '.join(CONDITION_SETS)}")
        if v["compare_split"] not in ("train", "val"):
            raise ValueError(f"eval.compare_split: expected train or val, got {v['compare_split']!r}")
        if v["compare_max"] is not None:
            v["compare_max"] = _whole(
                v["compare_max"], "compare_max", 1, "comparison conditions at most, or null for all"
            )
        v["examples"] = _examples(v["examples"])
        for key in ("speed_edges", "angle_edges"):
            v[key] = None if v[key] is None else _edges(v[key], key)
        from surrogates.symmetry import symmetry_names

        v["symmetry"] = None if v["symmetry"] is None else tuple(symmetry_names(v["symmetry"], "eval.symmetry"))
        for key in ("speeds", "angles", "shard"):
            v[key] = None if v[key] is None else str(v[key])
        for key in ("run_name", "run_dir", "lpips_net", "device"):
            v[key] = str(v[key])
        return cls(**v)

    def resolved(self) -> tuple[EvalOptions, str | None]:
        """The options with ``device`` and ``precision`` resolved against this machine (``auto``
        to a device; bf16 where it runs), and the warning a fallback gives (or None)."""
        from surrogates.hardware import eval_precision

        from .selection import resolve_device

        device = resolve_device(self.device)
        precision, warning = eval_precision(self.precision, device)
        return replace(self, device=device, precision=str(precision)), warning

    @property
    def inference(self) -> InferenceSettings:
        """How a field row without run settings of its own runs its surrogate."""
        return self.row_inference(None)

    def row_inference(self, own: RunSettings | None) -> InferenceSettings:
        """How a checkpoint row runs: the options where they are given, else the checkpoint's own
        run settings (``own``, its inference.json), else off."""
        impose = self.impose_slices if self.impose_slices is not None else bool(own and own.impose_slices)
        symmetry = self.symmetry if self.symmetry is not None else (own.symmetry if own else ())
        return InferenceSettings(self.device, self.precision, impose, symmetry, self.cpu_kernels)


def whole_number(value: Any, where: str, what: str = "") -> int:
    """An integer-valued option, the one rule of every count the evaluation reads: 2 and 2.0 are
    2; True, 2.7, 'two' and 1e30 are refused, naming ``where``."""
    expected = f"expected a whole number{f' ({what})' if what else ''}"
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}={value!r}: {expected}") from None
    if isinstance(value, (bool, str)) or not f.is_integer() or abs(f) >= 2**63:
        raise ValueError(f"{where}={value!r}: {expected}")
    return int(f)


def _whole(v: Any, key: str, minimum: int, what: str) -> int:
    n = whole_number(v, f"eval.{key}", what)
    if n < minimum:
        raise ValueError(f"eval.{key}={v!r}: expected a whole number >= {minimum} ({what})")
    return n


def _examples(raw: Any) -> tuple[tuple[float, float], ...]:
    out = []
    for ex in raw or []:
        try:
            pair = tuple(float(x) for x in ex)
            ok = len(pair) == 2 and all(math.isfinite(x) for x in pair)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(
                "eval.examples: expected [speed m/s, angle deg] pairs of finite numbers, got "
                f"{list(ex) if hasattr(ex, '__iter__') else ex!r}"
            )
        out.append(pair)
    return tuple(out)


def _edges(raw: Any, key: str) -> tuple[float, ...]:
    try:
        edges = tuple(float(x) for x in raw)
    except (TypeError, ValueError):
        edges = ()
    if len(edges) < 2 or not all(math.isfinite(x) for x in edges) or any(b <= a for a, b in zip(edges, edges[1:])):
        raise ValueError(f"eval.{key}={raw!r}: expected two or more increasing finite bin edges, or null")
    return edges
