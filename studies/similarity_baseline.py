"""Reynolds similarity as a surrogate: the nearest training condition, rescaled by the speed.

    python -m studies.similarity_baseline --dataset datasets/rans/rans_128.h5 \
        --split datasets/rans/split_128.json [--table FILE] [--checkpoint checkpoints/patchgan_grown_rans/model.ckpt] \
        [--slice-ckpt checkpoints/slice2d_rans/model.ckpt] [--conditions test] [--resolution 128]

At these Reynolds numbers (1e7-1e8) the RANS field normalised by the free stream, v / U, depends
on U only weakly (docs/rans.md, "Speed similarity": 0.013 U at most between 1.5 and 5 m/s at
0 deg). A CFD user with a table of solved conditions would therefore answer a new speed at a
solved heading by rescaling the nearest solved speed: ``v(U, theta) = v(U', theta') * U / U'``,
with ``theta'`` the nearest training heading and ``U'`` the nearest training speed there. This
study scores that rule beside a checkpoint with ``evaluate.py``'s own benchmark, report and
conditions (held-out by default; 36 starts, 3 random tie-breaks), as two rows:

* ``similarity_nearest``: the nearest heading's field, unrotated;
* ``similarity_interpolated``: between the two training headings that bracket theta, the two
  rescaled fields blended linearly in theta (a table's linear interpolation; the nearest heading
  at a training heading or outside their range).

Both read only the training conditions of ``--split``, so on conditions outside them they are a
fair baseline for a surrogate trained on the same ones. ``--split`` may differ from the
checkpoint's: with ``--angles`` and ``--conditions all`` a heading hold-out is scored (the
checkpoint's row is then not held out, and says so in its report's split labels).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from evaluation.score.sources import Source, file_fingerprint


def nearest_condition(speed: float, angle: float, train_speed: np.ndarray, train_angle: np.ndarray) -> int:
    """Index into the training arrays of the nearest heading (deg), then the nearest speed (m/s)
    at it; ties go to the lower index."""
    train_speed = np.asarray(train_speed, float)
    train_angle = np.asarray(train_angle, float)
    if train_speed.size == 0:
        raise ValueError("similarity baseline: the split has no training conditions")
    d_angle = np.abs(train_angle - float(angle))
    at = np.flatnonzero(np.isclose(d_angle, d_angle.min()))
    return int(at[np.argmin(np.abs(train_speed[at] - float(speed)))])


def bracketing_headings(angle: float, train_angle: np.ndarray) -> tuple[float, float, float]:
    """(lower heading, upper heading, weight of the lower) of the training headings (deg) that
    bracket ``angle``; at a training heading or outside their range, that or the nearest heading
    with weight 1."""
    h = np.unique(np.asarray(train_angle, float))
    a = float(angle)
    at = h[np.isclose(h, a)]
    if at.size or a <= h[0] or a >= h[-1]:
        near = float(at[0]) if at.size else float(h[np.argmin(np.abs(h - a))])
        return near, near, 1.0
    lo, hi = float(h[h < a].max()), float(h[h > a].min())
    return lo, hi, (hi - a) / (hi - lo)


def similarity_field(speed: float, train_field: np.ndarray, train_speed: float) -> np.ndarray:
    """A training field (R, R, R) m/s at ``train_speed`` rescaled to ``speed`` (m/s):
    v * U / U'."""
    if not train_speed > 0:
        raise ValueError(f"similarity baseline: training speed must be > 0 m/s, got {train_speed}")
    return np.asarray(train_field, np.float32) * np.float32(float(speed) / float(train_speed))


@dataclass
class SimilaritySource(Source):
    """The row ``similarity_<mode>``: the nearest training condition's field times U / U'
    (``mode="nearest"``), or the two bracketing headings' blended linearly (``"interpolated"``)."""

    dataset: str = ""
    split_file: str = ""
    mode: str = "nearest"
    _train: tuple | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        if self.mode not in ("nearest", "interpolated"):
            raise ValueError(f"similarity baseline: mode must be 'nearest' or 'interpolated', got {self.mode!r}")
        self.name = self.name or f"similarity_{self.mode}"
        for p in (self.dataset, self.split_file):
            if not Path(p).is_file():
                raise FileNotFoundError(f"{p}: file not found (row '{self.name}')")
        if not self.fingerprint:
            self.fingerprint = f"similarity-{self.mode}-" + file_fingerprint(self.dataset, self.split_file)

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_train"] = None
        return d

    def _training(self):
        if self._train is None:
            from surrogates.data.dataset import load_dataset
            from surrogates.data.split_file import read_split_file

            ds = load_dataset(self.dataset)
            idx, _, _ = read_split_file(self.split_file, np.asarray(ds.speed), np.asarray(ds.angle))
            self._train = (idx, np.asarray(ds.speed)[idx], np.asarray(ds.angle)[idx], ds)
        return self._train

    def predict(self, speed, angle, resolution, truth, solid):
        t0 = time.perf_counter()
        idx, sp, an, ds = self._training()
        if np.any(np.isclose(sp, float(speed)) & np.isclose(an, float(angle))):
            # the lookup would hand back the truth itself: never a score
            raise ValueError(
                f"{self.split_file}: (U={float(speed):g} m/s, {float(angle):g} deg) is one of the "
                "row's training conditions; "
                "score it on conditions outside them (eval.compare_train=false)"
            )

        def rescaled(heading: float) -> np.ndarray:
            k = nearest_condition(speed, heading, sp, an)
            return similarity_field(speed, ds.velocity[int(idx[k])], float(sp[k]))

        if self.mode == "nearest":
            v = rescaled(angle)
        else:
            lo, hi, w = bracketing_headings(angle, an)
            v = rescaled(lo) if w == 1.0 else np.float32(w) * rescaled(lo) + np.float32(1.0 - w) * rescaled(hi)
        if v.shape != np.shape(truth):
            raise ValueError(
                f"{self.dataset}: velocity grid {v.shape} differs from the planning grid {np.shape(truth)}"
            )
        return np.where(solid, 0.0, v).astype(np.float32), time.perf_counter() - t0

    # checkpoint_files() stays empty: the provenance stage reads checkpoints, and this row has none
    # (its training conditions are the split file's, which the fingerprint covers).


def similarity_rows(dataset: str, split_file: str):
    """The rows ``nearest`` and ``interpolated`` of the table of ``split_file``'s training solves."""

    def rows(checkpoint_rows):
        return [SimilaritySource(dataset=dataset, split_file=split_file, mode=m) for m in ("nearest", "interpolated")]

    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", default="checkpoints/patchgan_grown_rans/model.ckpt")
    ap.add_argument(
        "--slice-ckpt", default="checkpoints/slice2d_rans/model.ckpt", help="the checkpoint row's slice model"
    )
    ap.add_argument("--dataset", default="datasets/rans/rans_128.h5")
    ap.add_argument("--split", default="datasets/rans/split_128.json")
    ap.add_argument(
        "--table",
        default=None,
        help="the dataset file the similarity rows read --split's training solves from (default: --dataset), "
        "e.g. a rebuilt truth's training conditions while --dataset holds only the conditions scored",
    )
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--conditions", default="test", help="test (the checkpoint's held-out ones, default), val or all")
    ap.add_argument("--angles", default=None, help="LO:HI:STEP subset of the headings (deg), e.g. 15:35:10")
    ap.add_argument("--run-name", default="similarity_baseline")
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument(
        "--override",
        action="append",
        default=[],
        help="a further evaluate.py override for the checkpoint row, e.g. eval.symmetry=[] (repeatable)",
    )
    args = ap.parse_args()

    from studies.extra_rows import evaluate_with_rows

    extra = (
        ["build_if_missing=false", f"slice_ckpt={args.slice_ckpt}", "fid_encoder=null"]
        + ([f"eval.angles='{args.angles}'"] if args.angles else [])
        + args.override
    )
    print(
        evaluate_with_rows(
            similarity_rows(args.table or args.dataset, args.split),
            args.dataset,
            args.resolution,
            args.checkpoint,
            args.run_name,
            args.conditions,
            args.n_jobs,
            extra,
        )
    )


if __name__ == "__main__":
    main()
