"""Ensemble rows: several checkpoints and/or latent samples, combined into the field planned on.

An ensemble has M members: every (checkpoint, latent) pair of its checkpoints (a list or glob:
the last epochs of one run, a snapshot ensemble; or several seeds, a deep ensemble) and its K
latent samples per checkpoint (K = 1: the zero latent; K > 1: z ~ N(0, I), seeded). Each
member field v_m is (R, R, R) m/s on the planning grid. One ensemble gives three rows:

* ``<name>.expected_energy``: planned on sqrt(mean_m v_m^2). Entering a voxel costs
  0.5 rho C_D A v^2 x step length, linear in v^2, so a path's energy on that field is exactly
  the mean of its energies on the members: the exact search minimises the members' mean path
  energy (``docs/evaluation.md``, tested against brute force).
* ``<name>.mean_field``: planned on mean_m v_m (the per-voxel mean of the members' speed
  magnitudes; our fields are magnitudes, so this is the vector-wise mean Yoo et al. warn
  against, up to direction).
* ``<name>.risk_q90``: risk-averse, planned on sqrt(q90_m v_m^2), the per-voxel 90th
  percentile of the members' v^2: a voxel is as expensive as its bad case.
* ``<name>.calibrated_upper``: risk-aware on the calibrated scale: planned on
  sqrt(mean_m v_m^2 + q x std_m v_m^2), q the ensemble's split-conformal quantile
  (``calibrated_q``, fitted on the validation conditions: ``table_calibrated_coverage``). A
  path's energy on it is the members' mean energy plus q x the sum of the per-voxel spreads along
  it, at least centre + q x the path's own spread (a sum's standard deviation is at most the sum
  of its parts'): the search minimises an upper bound of the calibrated interval's top.

Every record of an ensemble row also keeps each chosen path's energy on every member
(``member_energy_j``, (M, K) J), the spread the uncertainty table compares with regret.

A checkpoint may come with a variance head (``variance_head: [one per ckpt]``, model=variance_head,
trained on that very file): it is then two members, mu - sigma and mu + sigma per voxel
(``surrogates.models.variance_head.sigma_points``): a heteroscedastic member.
"""

from __future__ import annotations

import glob
import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planning import energy_cost

from surrogates.inference.settings import InferenceSettings
from evaluation.score.sources import Source, file_fingerprint
from evaluation.score.options import whole_number

COMBINES = ("expected_energy", "mean_field", "risk_q90", "calibrated_upper")
RISK_QUANTILE = 0.9

_MEMBER_CACHE: dict = {}  # (ensemble fingerprint, speed, angle, R) -> (fields, seconds): one entry


def combine_members(fields: np.ndarray, how: str, calibrated_q: float | None = None) -> np.ndarray:
    """(M, R, R, R) member fields (m/s) -> the (R, R, R) float32 field a row plans on
    (``calibrated_q``: the conformal quantile, for ``calibrated_upper`` only)."""
    f = np.asarray(fields, np.float64)
    if how == "calibrated_upper":
        if calibrated_q is None or not np.isfinite(calibrated_q) or calibrated_q < 0:
            raise ValueError(
                "ensemble combine calibrated_upper: expected calibrated_q >= 0 (the ensemble's "
                f"conformal quantile), got {calibrated_q!r}"
            )
        sq = f * f
        return np.sqrt(sq.mean(0) + float(calibrated_q) * sq.std(0, ddof=1)).astype(np.float32)
    if how == "expected_energy":
        out = np.sqrt((f * f).mean(0))
    elif how == "mean_field":
        out = f.mean(0)
    elif how == "risk_q90":
        out = np.sqrt(np.quantile(f * f, RISK_QUANTILE, axis=0))
    else:
        raise ValueError(f"ensemble combine: expected one of {COMBINES}, got {how!r}")
    return out.astype(np.float32)


MAX_LATENTS = 1024  # latent samples per checkpoint
LATENT_BATCH = 16  # latents through the generators at once (15 MB a field at 64^3, 120 MB at 128^3)
MEMBER_BYTES = 6 * 1024**3  # every member field of one condition, held at once to combine them


def expand_checkpoints(patterns, where: str) -> list[str]:
    """Paths and globs -> the sorted, de-duplicated checkpoint files; none found is an error."""
    pats = [patterns] if isinstance(patterns, str) else list(patterns or [])
    out: list[str] = []
    for p in pats:
        hits = sorted(glob.glob(str(p)))
        if not hits:
            raise FileNotFoundError(f"{where}: {p!r} matches no checkpoint file")
        twice = [h for h in hits if h in out]
        if twice and not glob.has_magic(str(p)):  # [a, a]: a member named twice is a mistake, not one member
            raise ValueError(f"{where}: {twice[0]} is listed twice; an ensemble's members are distinct checkpoints")
        out += [h for h in hits if h not in out]
    if not out:
        raise ValueError(f"{where}: expected at least one checkpoint (a list of paths or globs)")
    return out


@dataclass
class EnsembleSource(Source):
    """One row of an ensemble (see the module): ``combine`` says which."""

    name: str = field()  # positional, first (the base's is keyword-only)
    slice_ckpt: str
    volume_ckpts: tuple[str, ...]
    latents: int = 1
    seed: int = 0
    combine: str = "expected_energy"
    inference: InferenceSettings = InferenceSettings()
    calibrated_q: float | None = None  # the conformal quantile, for combine calibrated_upper
    variance_heads: tuple[str, ...] = ()  # a variance head per volume checkpoint (or none)
    _pipes: list = field(default_factory=list, repr=False, compare=False)
    _heads: list = field(default_factory=list, repr=False, compare=False)

    def __post_init__(self):
        if self.combine not in COMBINES:
            raise ValueError(
                f"ensemble.{self.group or self.name}.combine: expected some of {list(COMBINES)}, got {self.combine!r}"
            )
        if isinstance(self.latents, bool) or not isinstance(self.latents, int) or not 1 <= self.latents <= MAX_LATENTS:
            raise ValueError(
                f"ensemble.{self.group or self.name}.latents={self.latents!r}: expected a whole "
                f"number in 1..{MAX_LATENTS} (1: the zero latent)"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**31:
            raise ValueError(
                f"ensemble.{self.group or self.name}.seed={self.seed!r}: expected a whole number in 0..{2**31 - 1}"
            )
        for p in (self.slice_ckpt, *self.volume_ckpts, *self.variance_heads):
            if not Path(p).is_file():
                raise FileNotFoundError(f"{p}: checkpoint not found (ensemble '{self.group or self.name}')")
        if self.variance_heads and (len(self.variance_heads) != len(self.volume_ckpts) or self.latents != 1):
            raise ValueError(
                f"ensemble.{self.group or self.name}.variance_head: expected one head per ckpt "
                f"({len(self.volume_ckpts)}), "
                f"got {len(self.variance_heads)}, and latents 1 (got {self.latents}): a head "
                "describes the zero-latent field"
            )
        if self.combine == "calibrated_upper" and (self.calibrated_q is None or not float(self.calibrated_q) >= 0):
            raise ValueError(
                f"ensemble.{self.group or self.name}.calibrated_q={self.calibrated_q!r}: combine "
                "calibrated_upper needs the ensemble's conformal quantile "
                "(q of table_calibrated_coverage, from a run with eval.compare_split=val), a number >= 0"
            )
        if not self.fingerprint:
            key = "|".join(
                [
                    file_fingerprint(self.slice_ckpt),
                    *(file_fingerprint(p) for p in self.volume_ckpts),
                    *(f"head={file_fingerprint(p)}" for p in self.variance_heads),
                    f"latents={self.latents}",
                    f"seed={self.seed}",
                    self.inference.cache_suffix(),
                ]
            )
            self.members_fingerprint = hashlib.sha1(key.encode()).hexdigest()[:12]
            self.fingerprint = f"{self.members_fingerprint}-{self.combine}" + (
                f"{float(self.calibrated_q):g}" if self.combine == "calibrated_upper" else ""
            )
        else:
            self.members_fingerprint = self.fingerprint.rsplit("-", 1)[0]

    def run_record(self) -> dict:
        return {
            "slice_ckpt": str(Path(self.slice_ckpt).resolve()),
            **self.inference.as_record(),
            "settings_from": "config",
        }

    def mirror_planes(self) -> tuple[str, ...]:
        return self.inference.symmetry

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_pipes"] = []
        d["_heads"] = []
        return d

    @property
    def n_members(self) -> int:
        return len(self.volume_ckpts) * self.latents * (2 if self.variance_heads else 1)

    def _latent_seeds(self) -> list[int | None]:
        return [None] if self.latents == 1 else [self.seed * 1_000_003 + j for j in range(self.latents)]

    def member_fields(self, speed: float, angle: float, resolution: int) -> tuple[np.ndarray, float]:
        """(M, R, R, R) float32 member fields (m/s) and the seconds they took; the last
        condition's are reused by the ensemble's other rows."""
        key = (self.members_fingerprint, round(float(speed), 4), round(float(angle), 4), int(resolution))
        if key in _MEMBER_CACHE:
            return _MEMBER_CACHE[key]
        if not self._pipes:
            role = f"ensemble.{self.group or self.name}.ckpt"
            self._pipes = [self.inference.pipeline(self.slice_ckpt, p, role) for p in self.volume_ckpts]
            if self.variance_heads:
                from surrogates.inference.heteroscedastic import load_head

                self._heads = [
                    load_head(h, p, f"ensemble.{self.group or self.name}.variance_head")
                    for h, p in zip(self.variance_heads, self.volume_ckpts)
                ]
        need = self.n_members * int(resolution) ** 3 * 4
        if need > MEMBER_BYTES:
            raise ValueError(
                f"ensemble.{self.group or self.name}: {self.n_members} members at {resolution}^3 need "
                f"{need / 1024**3:.1f} GiB, over the {MEMBER_BYTES / 1024**3:.0f} GiB budget; use "
                "fewer latents or members"
            )
        t0 = time.perf_counter()
        # a checkpoint's latent samples go through its generators in batches of LATENT_BATCH
        seeds = self._latent_seeds()
        if self._heads:
            from surrogates.inference.heteroscedastic import member_sigma_points

            fields = np.concatenate(
                [
                    member_sigma_points(pipe, head, speed, angle, resolution)
                    for pipe, head in zip(self._pipes, self._heads)
                ]
            )
        else:
            fields = np.concatenate(
                [
                    pipe.predict_many(speed, angle, resolution, seeds[i : i + LATENT_BATCH])[0]
                    for pipe in self._pipes
                    for i in range(0, len(seeds), LATENT_BATCH)
                ]
            )
        out = (fields, time.perf_counter() - t0)
        _MEMBER_CACHE.clear()
        _MEMBER_CACHE[key] = out
        return out

    def predict(
        self, speed: float, angle: float, resolution: int, truth: np.ndarray, solid: np.ndarray
    ) -> tuple[np.ndarray, float]:
        fields, secs = self.member_fields(speed, angle, resolution)
        t0 = time.perf_counter()
        return combine_members(fields, self.combine, self.calibrated_q), secs + time.perf_counter() - t0

    def record_extras(self, paths, speed: float, angle: float, resolution: int, voxel_m: float) -> dict:
        """Each chosen path's energy on every member field: (M, K) J."""
        fields, _ = self.member_fields(speed, angle, resolution)
        return {
            "member_energy_j": [[energy_cost(p, f, voxel_m) for p in paths] for f in fields],
            "n_members": int(len(fields)),
        }

    def checkpoint_files(self) -> list[str]:
        return [self.slice_ckpt, *self.volume_ckpts]


def ensemble_sources(spec, slice_ckpt: str, inference: InferenceSettings = InferenceSettings()) -> list[EnsembleSource]:
    """``ensemble`` config -> rows: ``{name: {ckpt: [paths or globs], latents: 1, seed: 0,
    combine: [expected_energy, mean_field, risk_q90]}}``; each (name, combine) is a row."""
    from surrogates.names import check_name

    rows: list[EnsembleSource] = []
    for name, e in (spec or {}).items():
        if e is None:
            continue
        where = f"ensemble.{name}"
        check_name(name, f"{where}: the ensemble's name")
        if not hasattr(e, "get") or e.get("ckpt") is None:
            raise ValueError(
                f"{where}: expected a mapping with ckpt: [paths or globs] (and optionally latents, seed, combine)"
            )
        unknown = set(e.keys()) - {"ckpt", "latents", "seed", "combine", "calibrated_q", "variance_head"}
        if unknown:
            raise ValueError(
                f"{where}: unknown key(s) {sorted(unknown)}; expected ckpt, latents, seed, "
                "combine, calibrated_q, variance_head"
            )
        ckpts = expand_checkpoints(e.get("ckpt"), f"{where}.ckpt")
        heads = (
            tuple(expand_checkpoints(e.get("variance_head"), f"{where}.variance_head"))
            if e.get("variance_head")
            else ()
        )
        q = e.get("calibrated_q")
        if q is not None:
            try:
                q = float(q)
            except (TypeError, ValueError):
                raise ValueError(f"{where}.calibrated_q={q!r}: expected a number >= 0") from None
        combines = e.get("combine") or [c for c in COMBINES if c != "calibrated_upper" or q is not None]
        combines = [combines] if isinstance(combines, str) else list(combines)
        latents, seed = (whole_number(e.get(k, d), f"{where}.{k}") for k, d in (("latents", 1), ("seed", 0)))
        for how in combines:
            rows.append(
                EnsembleSource(
                    f"{name}.{how}",
                    slice_ckpt,
                    tuple(ckpts),
                    latents,
                    seed,
                    str(how),
                    inference,
                    group=str(name),
                    calibrated_q=q,
                    variance_heads=heads,
                )
            )
    return rows
