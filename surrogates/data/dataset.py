"""The wakeplan dataset file (HDF5; the format table is in the README): validated reader, atomic writer.

Layout::

    speed            (N,) float32, m/s
    angle            (N,) float32, degrees
    velocity         (N, R, R, R) float16|float32, m/s, chunked per sample, gzip
    velocity_vector  (N, 3, R, R, R), optional, m/s
    solid            (R, R, R) bool
    attrs: domain_m (3,), origin_m (3,), resolution, goal_index (3,), source, units='m/s',
           format_version
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator

import h5py
import numpy as np

from ..atomic import atomic_path

FORMAT_VERSION = 1
REQUIRED_ATTRS = ("domain_m", "origin_m", "resolution", "goal_index", "source", "units", "format_version")


class DatasetError(ValueError):
    """A dataset file that does not match the dataset format; the message names file and key."""


def _err(path, key, expected, got) -> DatasetError:
    return DatasetError(f"{path}: key '{key}': expected {expected}, got {got}")


class VelocityView:
    """Lazily indexed velocity: ``view[i]`` -> (R, R, R) float32 m/s, checked finite."""

    def __init__(self, ds: "WakeDataset", key: str = "velocity"):
        self._ds, self._key = ds, key

    def __len__(self) -> int:
        return self._ds.n_conditions

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self._ds._file()[self._key].shape)

    def __getitem__(self, i: int) -> np.ndarray:
        n = len(self)
        i = int(i)
        if not -n <= i < n:
            raise IndexError(f"{self._ds.path}: key '{self._key}': index {i} outside 0..{n - 1}")
        try:
            arr = np.asarray(self._ds._file()[self._key][i % n], dtype=np.float32)
        except OSError as exc:  # HDF5's own words name neither the file nor the sample
            raise DatasetError(
                f"{self._ds.path}: {self._key}[{i % n}] could not be read ({exc}); "
                "was the file replaced or truncated while it was open?"
            ) from exc
        if not np.isfinite(arr).all():
            bad = int((~np.isfinite(arr)).sum())
            raise _err(
                self._ds.path, f"{self._key}[{i % n}]", "finite values (no NaN or inf)", f"{bad} non-finite values"
            )
        if self._key == "velocity" and arr.size and arr.min() < 0:
            raise _err(self._ds.path, f"{self._key}[{i % n}]", "magnitudes >= 0 m/s", f"min {float(arr.min()):.4g} m/s")
        return arr

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(len(self)):
            yield self[i]


class WakeDataset:
    """A validated, read-only dataset file. Use :func:`load_dataset`.

    Attributes: ``speed`` (N,) m/s, ``angle`` (N,) deg, ``velocity`` lazy (N, R, R, R) m/s,
    ``solid`` (R, R, R) bool, ``goal_index`` (3,) int, ``voxel_m`` m, ``domain_m`` (3,) m,
    ``origin_m`` (3,) m, ``resolution``, ``source``, ``has_vectors``.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._h5: h5py.File | None = None
        self._h5_pid = os.getpid()
        self._validate()
        self.velocity = VelocityView(self, "velocity")
        self.velocity_vector = VelocityView(self, "velocity_vector") if self.has_vectors else None

    def _file(self) -> h5py.File:
        # h5py handles are not fork-safe: a DataLoader worker forked from the process that
        # opened the file opens its own instead of using the inherited one
        if self._h5 is None or self._h5_pid != os.getpid():
            self._h5 = h5py.File(self.path, "r")
            self._h5_pid = os.getpid()
        return self._h5

    def close(self) -> None:
        if self._h5 is not None:
            self._h5.close()
            self._h5 = None

    def __enter__(self) -> "WakeDataset":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __getstate__(self):  # DataLoader workers reopen the file themselves
        state = self.__dict__.copy()
        state["_h5"] = None
        return state

    def __len__(self) -> int:
        return self.n_conditions

    def _validate(self) -> None:
        p = self.path
        if not p.exists():
            raise FileNotFoundError(f"{p}: dataset file not found")
        if not h5py.is_hdf5(p):
            raise DatasetError(f"{p}: not an HDF5 file (truncated or wrong format); expected a wakeplan dataset")
        try:
            f = self._file()
            keys = set(f.keys())
        except OSError as exc:
            raise DatasetError(f"{p}: cannot be read as HDF5 (truncated?): {exc}") from exc
        for key in ("speed", "angle", "velocity", "solid"):
            if key not in keys:
                raise _err(p, key, "a dataset", "nothing (key missing)")
        for key in REQUIRED_ATTRS:
            if key not in f.attrs:
                raise _err(p, f"attrs/{key}", "an attribute", "nothing (attribute missing)")
        R = f.attrs["resolution"]
        if not (np.ndim(R) == 0 and int(R) == R and int(R) >= 8):
            raise _err(p, "attrs/resolution", "an integer >= 8", repr(R))
        R = int(R)
        speed, angle = f["speed"], f["angle"]
        if speed.ndim != 1:
            raise _err(p, "speed", "shape (N,)", speed.shape)
        n = speed.shape[0]
        for key, ds in (("speed", speed), ("angle", angle)):
            if ds.shape != (n,):
                raise _err(p, key, f"shape ({n},)", ds.shape)
            if ds.dtype != np.float32:
                raise _err(p, key, "dtype float32", ds.dtype)
            vals = ds[()]
            if not np.isfinite(vals).all():
                raise _err(p, key, "finite values", "NaN or inf")
        if (speed[()] <= 0).any():
            raise _err(p, "speed", "positive speeds (m/s)", f"min {float(speed[()].min())}")
        vel = f["velocity"]
        if vel.shape != (n, R, R, R):
            raise _err(p, "velocity", f"shape ({n}, {R}, {R}, {R})", vel.shape)
        if vel.dtype not in (np.float16, np.float32):
            raise _err(p, "velocity", "dtype float16 or float32", vel.dtype)
        self.has_vectors = "velocity_vector" in keys
        if self.has_vectors:
            vv = f["velocity_vector"]
            if vv.shape != (n, 3, R, R, R):
                raise _err(p, "velocity_vector", f"shape ({n}, 3, {R}, {R}, {R})", vv.shape)
            if vv.dtype not in (np.float16, np.float32):
                raise _err(p, "velocity_vector", "dtype float16 or float32", vv.dtype)
        solid = f["solid"]
        if solid.shape != (R, R, R):
            raise _err(p, "solid", f"shape ({R}, {R}, {R})", solid.shape)
        if solid.dtype != np.bool_:
            raise _err(p, "solid", "dtype bool", solid.dtype)
        for key in ("domain_m", "origin_m"):
            v = np.asarray(f.attrs[key], dtype=float)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise _err(p, f"attrs/{key}", "3 finite floats (m)", v.tolist())
        dom = np.asarray(f.attrs["domain_m"], float)
        if (dom <= 0).any() or not np.allclose(dom, dom[0]):
            raise _err(p, "attrs/domain_m", "a cube: 3 equal positive lengths (m)", dom.tolist())
        goal = np.asarray(f.attrs["goal_index"])
        if goal.shape != (3,) or not np.issubdtype(goal.dtype, np.integer) or (goal < 0).any() or (goal >= R).any():
            raise _err(p, "attrs/goal_index", f"3 integers in 0..{R - 1}", goal.tolist())
        self.solid = np.asarray(solid[()], dtype=bool)
        if self.solid[tuple(goal)]:
            raise _err(p, "attrs/goal_index", "a traversable (non-solid) voxel", f"{goal.tolist()} is solid")
        units = f.attrs["units"]
        units = units.decode() if isinstance(units, bytes) else str(units)
        if units != "m/s":
            raise _err(p, "attrs/units", "'m/s'", repr(units))
        ver = int(f.attrs["format_version"])
        if ver != FORMAT_VERSION:
            raise _err(p, "attrs/format_version", FORMAT_VERSION, ver)
        src = f.attrs["source"]
        self.source = src.decode() if isinstance(src, bytes) else str(src)
        self.speed = np.asarray(speed[()], np.float32)
        self.angle = np.asarray(angle[()], np.float32)
        self.n_conditions = n
        self.resolution = R
        self.domain_m = tuple(float(v) for v in dom)
        self.origin_m = tuple(float(v) for v in np.asarray(f.attrs["origin_m"], float))
        self.voxel_m = self.domain_m[0] / R
        self.goal_index = tuple(int(v) for v in goal)
        self.velocity_dtype = np.dtype(vel.dtype)
        meta = f.attrs.get("metadata", "{}")
        self.metadata = json.loads(meta.decode() if isinstance(meta, bytes) else meta)

    def check_all_finite(self) -> None:
        """Read every sample and raise :class:`DatasetError` at the first NaN or inf."""
        for i in range(self.n_conditions):
            self.velocity[i]

    def condition_index(self, speed: float, angle: float, atol: float = 1e-4) -> int:
        """Index of the condition (speed m/s, angle deg), or KeyError."""
        hit = np.flatnonzero((np.abs(self.speed - speed) <= atol) & (np.abs(self.angle - angle) <= atol))
        if hit.size == 0:
            raise KeyError(f"{self.path}: no condition with speed {speed} m/s and angle {angle} deg")
        return int(hit[0])


def load_dataset(path: str | os.PathLike) -> WakeDataset:
    """Open and validate a dataset file; raises :class:`DatasetError` naming file and key."""
    return WakeDataset(path)


@dataclass
class DatasetHeader:
    """Grid-level metadata of a dataset being written."""

    resolution: int
    solid: np.ndarray
    goal_index: tuple[int, int, int]
    domain_m: tuple[float, float, float]
    origin_m: tuple[float, float, float]
    source: str
    metadata: dict | None = None


def write_dataset(
    path: str | os.PathLike,
    header: DatasetHeader | Callable[[], DatasetHeader],
    samples: Iterable[tuple[int, float, float, np.ndarray]],
    n_conditions: int,
    *,
    resolution: int | None = None,
    dtype: str = "float16",
    compression_level: int = 4,
    vectors: bool = False,
) -> Path:
    """Write a dataset atomically: to a temporary file beside ``path``, then rename.

    ``samples`` yields ``(index, speed m/s, angle deg, velocity)`` with velocity (R, R, R) m/s, or
    with ``vectors=True`` ``(index, speed, angle, (magnitude, vector (3, R, R, R)))``. Every index in
    0..n_conditions-1 must appear once. Non-finite values are refused before anything is renamed.
    ``header`` may be a callable, called once all samples are written, for importers whose solid
    mask is known only at the end; ``resolution`` is then required.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    R = int(resolution if resolution is not None else header.resolution)
    if dtype not in ("float16", "float32"):
        raise ValueError(f"dtype: expected 'float16' or 'float32', got {dtype!r}")
    with atomic_path(path) as tmp, _h5_writer(tmp, path) as f:
        speed = np.full(n_conditions, np.nan, np.float32)
        angle = np.full(n_conditions, np.nan, np.float32)
        kw = dict(compression="gzip", compression_opts=compression_level, shuffle=True)
        vel = f.create_dataset("velocity", (n_conditions, R, R, R), dtype=dtype, chunks=(1, R, R, R), **kw)
        vv = None
        if vectors:
            vv = f.create_dataset(
                "velocity_vector", (n_conditions, 3, R, R, R), dtype=dtype, chunks=(1, 3, R, R, R), **kw
            )
        seen = np.zeros(n_conditions, bool)
        for i, s, a, v in samples:
            vec = None
            if vectors:
                v, vec = v
            v = np.asarray(v, np.float32)
            if v.shape != (R, R, R):
                raise _err(path, f"velocity[{i}]", f"shape ({R}, {R}, {R})", v.shape)
            if not np.isfinite(v).all():
                raise _err(path, f"velocity[{i}]", "finite values", "NaN or inf")
            if v.size and v.min() < 0:
                raise _err(path, f"velocity[{i}]", "magnitudes >= 0 m/s", f"min {float(v.min()):.4g} m/s")
            vel[i] = v
            if vec is not None:
                vv[i] = np.asarray(vec, np.float32)
            speed[i], angle[i] = s, a
            seen[i] = True
        if not seen.all():
            raise ValueError(f"{path}: samples missing for indices {np.flatnonzero(~seen)[:10].tolist()}")
        if callable(header):
            header = header()
        f.create_dataset("speed", data=speed)
        f.create_dataset("angle", data=angle)
        f.create_dataset("solid", data=np.asarray(header.solid, bool), compression="gzip")
        f.attrs["domain_m"] = np.asarray(header.domain_m, np.float64)
        f.attrs["origin_m"] = np.asarray(header.origin_m, np.float64)
        f.attrs["resolution"] = R
        f.attrs["goal_index"] = np.asarray(header.goal_index, np.int64)
        f.attrs["source"] = header.source
        f.attrs["units"] = "m/s"
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["metadata"] = json.dumps(header.metadata or {})
    return path


@contextlib.contextmanager
def _h5_writer(tmp: Path, path: Path) -> Iterator[h5py.File]:
    """An HDF5 file open for writing at ``tmp`` that is always closed, even when the disk fills.

    On a full disk HDF5 fails to flush at close and keeps the file open; h5py then retries when
    the objects are collected and the interpreter crashes (exit 139). Truncating the doomed
    temporary frees the space so the close completes; the error names the real file."""
    f = h5py.File(tmp, "w")
    try:
        yield f
        f.close()
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.truncate(tmp, 0)
        with contextlib.suppress(Exception):
            f.close()
        # h5py raises OSError on a failed write, RuntimeError ("errno = 28") on a failed close
        full = (isinstance(exc, OSError) and exc.errno == errno.ENOSPC) or (
            isinstance(exc, (OSError, RuntimeError)) and ("No space left" in str(exc) or "errno = 28" in str(exc))
        )
        if full:
            raise OSError(
                errno.ENOSPC, f"{path}: no space left on device while writing the dataset; nothing was written"
            ) from None
        raise


def dataset_fingerprint(path: str | Path) -> str:
    """``name:size:mtime`` of a dataset file: the key caches derived from it are filed under,
    so a rebuilt or replaced file never meets results computed from its predecessor."""
    st = os.stat(path)
    return f"{Path(path).name}:{st.st_size}:{int(st.st_mtime)}"
