"""The evaluation cache: one JSON entry per (condition, row), keyed by everything that decides
it, carrying a checksum of its content; an entry that fails its checks is computed again, and
the records a report is built from must keep the invariant that ``cfd`` is the exact optimum."""

from __future__ import annotations

import functools
from dataclasses import fields
import hashlib
import json
from pathlib import Path

import numpy as np

from planning.metrics import PathMetrics
from surrogates.atomic import atomic_write_text
from surrogates.data.dataset import dataset_fingerprint

from evaluation.score.sources import file_fingerprint

# 2: geometric tie-break, rasterised waypoint rows, collisions; 3: paths and kind kept;
# 4: waypoint rasters without staircase corners
SCORING_VERSION = 4


def _encoder_fingerprint(path: str | None) -> str | None:
    """The FID encoder enters the cache key by content: a retrained encoder is new features."""
    if not path or not Path(path).is_file():
        return None
    st = Path(path).stat()
    return _content_fingerprint(str(Path(path).resolve()), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=8)
def _content_fingerprint(path: str, mtime_ns: int, size: int) -> str:
    """Hashed once per file version (the key changes when the file is rewritten)."""
    return file_fingerprint(path)


def cache_path(
    cache_dir: Path,
    settings,
    index: int,
    speed: float,
    angle: float,
    planner: str,
    fingerprint: str,
    reconstruction: bool,
) -> Path:
    key = {
        "dataset": dataset_fingerprint(settings.dataset),
        "index": index,
        "speed": round(float(speed), 4),
        "angle": round(float(angle), 4),
        "planner": planner,
        "fingerprint": fingerprint,
        "n_starts": settings.n_starts,
        "seed": settings.seed,
        "reconstruction": reconstruction,
        "wake_radius_m": settings.wake_radius_m,
        "fid_encoder": _encoder_fingerprint(settings.fid_encoder) if reconstruction else None,
        "scoring": SCORING_VERSION,
        "tie_break_samples": settings.tie_break_samples if planner == "current" else 0,
    }
    h = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    return cache_dir / planner / f"c{index:05d}_{h}.json"


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _checksum(obj: dict) -> str:
    body = {k: v for k, v in obj.items() if k != "checksum"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=_jsonable).encode()).hexdigest()[:32]


def write_entry(path: Path, obj: dict) -> None:
    """A cache entry, with the checksum of its content (an edited or damaged entry is redone)."""
    obj = json.loads(json.dumps(obj, default=_jsonable))  # the form it is read back in
    obj["checksum"] = _checksum(obj)
    atomic_write_text(path, json.dumps(obj))


PER_START = tuple(f.name for f in fields(PathMetrics)) + ("planned_cost_j",)


def read_entry(path: Path, n_starts: int) -> tuple[dict | None, str]:
    """(record, "") for a sound cache entry, else (None, why): unreadable or truncated JSON, a
    checksum that does not match its content, or per-start columns of the wrong length."""
    try:
        obj = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        return None, f"unreadable ({type(exc).__name__}: {str(exc)[:80]})"
    if not isinstance(obj, dict) or obj.get("checksum") != _checksum(obj):
        return None, "checksum does not match the content (edited, damaged or from an older version)"
    for key in PER_START:
        if not isinstance(obj.get(key), list) or len(obj[key]) != n_starts:
            return None, f"column {key!r}: expected {n_starts} values"
    del obj["checksum"]  # the cache's own field, not the record's
    return obj, ""


def check_cfd_optimal(records, rel: float = 1e-9) -> None:
    """The invariant every report keeps: ``cfd`` is the exact optimum on the truth, so no
    collision-free path of any row costs less from the same start. ValueError naming the row,
    condition and start when a record breaks it (a damaged cache or a scoring defect)."""
    cfd = {r.index: r.energy_j for r in records if r.planner == "cfd"}
    for r in records:
        base = cfd.get(r.index)
        if base is None or r.planner == "cfd":
            continue
        e = r.energy_j
        ok = ~r.collision
        bad = np.flatnonzero(ok & (e < base * (1 - rel)))
        if bad.size:
            k = int(bad[0])
            raise ValueError(
                f"row '{r.planner}', condition {r.index} (U={r.speed:g} m/s, {r.angle:g} deg), start {k}: "
                f"energy {e[k]:.6g} J below cfd's {base[k]:.6g} J, which is the exact optimum; "
                "the report is not written"
            )
