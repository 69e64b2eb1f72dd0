"""Join dataset files of one grid into one: the conditions of a build made in parts (shards run on
other machines, a RANS build finished in another session whose case folders are gone).

The files must agree on everything but their conditions: resolution, solid mask, goal voxel,
domain, origin, source and whether they carry ``velocity_vector``; the first difference is named
with both files. A condition (speed, angle) found in more than one file is written once, from the
first file that has it, and reported with the largest |v| difference between the copies (m/s): two
solves of one condition, e.g. from rest and restarted from a neighbour's fields, should agree.
Copies that differ by more than ``CONFLICT_RTOL`` of the condition's speed are two different
truths: the merge is refused, naming both files, unless ``on_conflict="first"``. Files whose
``metadata.case`` (mesh, residual target, ...) differ are refused: one file, one case.
The merged file lists its conditions in (angle, speed) order, so the same parts give the same file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .dataset import DatasetError, DatasetHeader, WakeDataset, dataset_fingerprint, load_dataset, write_dataset
from .ranges import condition_key as _key


@dataclass
class MergeReport:
    """What :func:`merge_datasets` wrote. ``duplicates``: one line per condition found twice."""

    path: Path
    n_conditions: int
    per_file: list[tuple[str, int]]
    duplicates: list[str] = field(default_factory=list)

    def text(self) -> str:
        lines = [
            f"wrote {self.path}: {self.n_conditions} conditions from "
            + ", ".join(f"{n} of {p}" for p, n in self.per_file)
        ]
        lines += [f"  duplicate: {d}" for d in self.duplicates]
        return "\n".join(lines)


def _check_same_grid(first: WakeDataset, other: WakeDataset) -> None:
    checks = (
        ("attrs/resolution", first.resolution, other.resolution),
        ("attrs/source", first.source, other.source),
        ("attrs/goal_index", first.goal_index, other.goal_index),
        ("attrs/domain_m", first.domain_m, other.domain_m),
        ("attrs/origin_m", first.origin_m, other.origin_m),
        ("velocity_vector", "present" if first.has_vectors else "absent", "present" if other.has_vectors else "absent"),
    )
    for key, want, got in checks:
        same = np.allclose(want, got) if key in ("attrs/domain_m", "attrs/origin_m") else want == got
        if not same:
            raise DatasetError(
                f"{other.path}: {key} is {got}; expected {want} as in {first.path} (files of one grid only)"
            )
    from .rans.case import recorded_settings
    from .rans.records import mismatch

    case0, case1 = (
        recorded_settings(c) if isinstance(c, dict) else c
        for c in (first.metadata.get("case"), other.metadata.get("case"))
    )
    if case0 != case1:
        diff = mismatch(case1 or {}, case0 or {}) if isinstance(case0, dict) else f"{case1!r} vs {case0!r}"
        raise DatasetError(
            f"{other.path}: metadata.case differs from {first.path} ({diff}); expected one case "
            "(files built with the same mesh and solver settings)"
        )
    if not np.array_equal(first.solid, other.solid):
        n = int((first.solid != other.solid).sum())
        raise DatasetError(f"{other.path}: solid differs from {first.path} in {n} voxels; expected the same mask")


def _merged_metadata(parts: list[WakeDataset], kept: list[tuple[int, int]]) -> dict:
    """The first file's metadata; per-condition lists (``conditions``) follow the kept rows, and
    ``left_out`` keeps only conditions no part supplies, each once with the last part's reason."""
    meta = dict(parts[0].metadata)
    if all(
        isinstance(p.metadata.get("conditions"), list) and len(p.metadata["conditions"]) == p.n_conditions
        for p in parts
    ):
        meta["conditions"] = [parts[f].metadata["conditions"][i] for f, i in kept]
    have = {_key(parts[f].speed[i], parts[f].angle[i]) for f, i in kept}
    # one line per condition: the last part's reason (parts come oldest first, so a condition an
    # early part had "not solved yet" keeps the later part's "not converged ...")
    left: dict = {}
    for p in parts:
        for line in p.metadata.get("left_out", []) or []:
            try:
                s = float(line.split("U=")[1].split(" m/s")[0])
                a = float(line.split("angle=")[1].split(" deg")[0])
            except (IndexError, ValueError):
                left[line] = line
                continue
            if _key(s, a) not in have:
                left.pop(_key(s, a), None)  # re-inserted: the order follows the last part's
                left[_key(s, a)] = line
    if left or "left_out" in meta:
        meta["left_out"] = list(left.values())
    meta["merged_from"] = [
        {"file": str(p.path), "fingerprint": dataset_fingerprint(p.path), "conditions": p.n_conditions} for p in parts
    ]
    return meta


CONFLICT_RTOL = 0.02  # of U: two solves of one condition agree far better (0.1-0.5 % measured)


def merge_datasets(paths, out: str | Path, on_conflict: str = "refuse") -> MergeReport:
    """Write ``out`` with every condition of ``paths`` (at least two dataset files of one grid)."""
    if on_conflict not in ("refuse", "first"):
        raise ValueError(f"--on-conflict: expected 'refuse' or 'first', got {on_conflict!r}")
    paths = [Path(p) for p in paths]
    if len(paths) < 2:
        raise ValueError(f"merge: expected at least two dataset files, got {len(paths)}")
    out = Path(out)
    if any(out.resolve() == p.resolve() for p in paths if p.exists()):
        raise ValueError(
            f"--out {out}: is one of the inputs; expected a new file (the inputs are read while it is written)"
        )
    parts = [load_dataset(p) for p in paths]
    try:
        for p in parts[1:]:
            _check_same_grid(parts[0], p)
        first_of: dict[tuple[float, float], tuple[int, int]] = {}
        dup_of: dict[tuple[float, float], list[tuple[int, int]]] = {}
        for f, p in enumerate(parts):
            for i in range(p.n_conditions):
                k = _key(p.speed[i], p.angle[i])
                if k in first_of:
                    dup_of.setdefault(k, []).append((f, i))
                else:
                    first_of[k] = (f, i)
        order = sorted(first_of, key=lambda k: (k[1], k[0]))
        kept = [first_of[k] for k in order]
        duplicates = []
        for k, others in sorted(dup_of.items(), key=lambda kv: (kv[0][1], kv[0][0])):
            f0, i0 = first_of[k]
            v0 = np.asarray(parts[f0].velocity[i0], np.float32)
            for f, i in others:
                diff = float(np.abs(np.asarray(parts[f].velocity[i], np.float32) - v0).max())
                if diff > CONFLICT_RTOL * k[0] and on_conflict == "refuse":
                    raise DatasetError(
                        f"{paths[f]}: U={k[0]:g} m/s, angle={k[1]:g} deg differs from its copy in {paths[f0]} by "
                        f"{diff:.3g} m/s ({diff / k[0]:.0%} of U); expected copies within {CONFLICT_RTOL:.0%} of U "
                        "(drop one file, or --on-conflict first to keep the first file's)"
                    )
                duplicates.append(
                    f"U={k[0]:g} m/s, angle={k[1]:g} deg: in {paths[f0]} and {paths[f]} "
                    f"(max |v| difference {diff:.3g} m/s); kept {paths[f0]}'s"
                )
        first = parts[0]
        header = DatasetHeader(
            resolution=first.resolution,
            solid=first.solid,
            goal_index=first.goal_index,
            domain_m=first.domain_m,
            origin_m=first.origin_m,
            source=first.source,
            metadata=_merged_metadata(parts, kept),
        )
        vectors = first.has_vectors
        dtype = "float32" if any(p.velocity_dtype == np.float32 for p in parts) else "float16"

        def samples():
            for j, (f, i) in enumerate(kept):
                p = parts[f]
                v = p.velocity[i]
                yield (j, float(p.speed[i]), float(p.angle[i]), (v, p.velocity_vector[i]) if vectors else v)

        path = write_dataset(out, header, samples(), len(kept), dtype=dtype, vectors=vectors)
        per_file = [(str(paths[f]), sum(1 for g, _ in kept if g == f)) for f in range(len(parts))]
        return MergeReport(path, len(kept), per_file, duplicates)
    finally:
        for p in parts:
            p.close()
