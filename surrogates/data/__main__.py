"""Command line: ``python -m surrogates.data {synth,rans,merge,import-wakeset,summary,demo,figure,vtk}``."""

from __future__ import annotations

import argparse
import errno
import os
import shlex
import sys

from ..cli import run_cli, whole
from .build import DEFAULT_ANGLES, DEFAULT_SPEEDS, build_synthetic, default_workers, summarise


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m surrogates.data", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)

    s = sub.add_parser("synth", help="build a synthetic-wake dataset file")
    s.add_argument("--resolution", type=int, default=64)
    s.add_argument("--out", required=True)
    s.add_argument("--speeds", default=DEFAULT_SPEEDS, help="LO:HI:STEP m/s, inclusive")
    s.add_argument("--angles", default=DEFAULT_ANGLES, help="LO:HI:STEP deg, inclusive")
    s.add_argument("--dtype", choices=("float16", "float32"), default="float16")
    s.add_argument(
        "--workers", type=int, default=default_workers(), help="processes (default: 2 where there are 2 cores)"
    )

    r = sub.add_parser("rans", help="build a RANS dataset with OpenFOAM (simpleFoam, k-omega SST): docs/rans.md")
    r.add_argument("--resolution", type=whole(8, 256), default=128, help="voxels per axis of the file written")
    r.add_argument("--out", default=None, help="dataset file (needed unless --shard)")
    r.add_argument("--speeds", default="0.5:5.0:0.5", help="LO:HI:STEP m/s, inclusive")
    r.add_argument("--angles", default=DEFAULT_ANGLES, help="LO:HI:STEP deg, inclusive")
    r.add_argument("--mesh", choices=("coarse", "medium", "fine"), default="medium")
    r.add_argument("--cases", default="outputs/rans_cases", help="folder of the case folders (kept; a rerun resumes)")
    r.add_argument(
        "--workers", type=whole(1), default=default_workers(), help="cases solved at once (one heading each)"
    )
    r.add_argument("--procs", type=int, default=1, help="MPI ranks per case (serial is faster on 2 cores)")
    r.add_argument(
        "--shard", default=None, help="i/n: solve the i-th of n blocks of conditions (no file unless all are done)"
    )
    r.add_argument("--residual", type=float, default=1e-4, help="converged: every initial residual below this")
    r.add_argument("--max-iterations", type=whole(10, 1_000_000), default=1000)
    r.add_argument(
        "--sample", default="64,128", help="resolutions every case is averaged onto (8, 16, 32, 64, 128, 256)"
    )
    r.add_argument("--timeout", type=float, default=3600.0, help="seconds one solver run may take")
    r.add_argument("--keep-fields", action="store_true", help="keep each case's mesh and time folders")
    r.add_argument("--retry-failed", action="store_true", help="solve again the conditions that did not converge")
    r.add_argument("--no-vectors", action="store_true", help="leave velocity_vector out of the file")
    r.add_argument(
        "--collect",
        action="store_true",
        help="solve nothing: write --out from the conditions solved so far (the rest listed as left out)",
    )
    r.add_argument(
        "--skip-done",
        default=None,
        metavar="A.h5,B.h5",
        help="neither solve nor write the conditions already in these files of the same case (earlier "
        "--collect parts; join them with merge)",
    )
    r.add_argument("--dtype", choices=("float16", "float32"), default="float16")
    r.add_argument(
        "--propeller",
        choices=("calibrated", "none"),
        default="calibrated",
        help="the actuator disk with the shipped thrust curve (thrust = drag), or the unpropelled hull",
    )
    r.add_argument("--no-swirl", action="store_true", help="the disk's thrust without its torque")
    r.add_argument("--no-layers", action="store_true", help="no prism layers on the hull (wall cells at y+ 1e3-1e4)")
    r.add_argument(
        "--turbulence",
        choices=("kOmegaSST", "realizableKE"),
        default="kOmegaSST",
        help="RAS model: k-omega SST with Spalding's wall function, or the paper's realizable k-epsilon "
        "with standard wall functions",
    )
    r.add_argument(
        "--bay-open",
        action="store_true",
        help="the payload bay cut into the hull (time-averaged once the forces vary < 1 %% over 100 "
        "iterations); the dataset keeps it closed. Use its own --cases folder",
    )

    j = sub.add_parser("merge", help="join dataset files of one grid (a build made in parts) into one")
    j.add_argument(
        "paths",
        nargs="+",
        help="two or more dataset files; a condition in several is taken from the first (copies must agree)",
    )
    j.add_argument("--out", required=True)
    j.add_argument(
        "--on-conflict",
        choices=("refuse", "first"),
        default="refuse",
        help="two copies of a condition more than 2 %% of U apart: refuse (default) or keep the first file's",
    )

    w = sub.add_parser("import-wakeset", help="import WAKESET Fluent CSV exports")
    w.add_argument("root")
    w.add_argument("--out", required=True)
    w.add_argument("--resolution", type=int, default=128)
    w.add_argument("--speed-scale", type=float, default=0.01, help="m/s per unit of the name's speed digits")
    w.add_argument("--domain", type=float, default=None, help="cube edge (m); default: extent of the cells")
    w.add_argument("--origin", type=str, default=None, help="grid corner x,y,z (m); default: centred on the cells")
    w.add_argument(
        "--max-distance", type=float, default=0.9, help="voxel edges; voxels further from any cell are solid"
    )
    w.add_argument("--vectors", action="store_true", help="also store velocity_vector")
    w.add_argument("--dtype", choices=("float16", "float32"), default="float16")
    w.add_argument(
        "--skip-bad", action="store_true", help="leave out (and list) misnamed or cut exports instead of stopping"
    )

    c = sub.add_parser("card", help="write a RANS dataset file's data card beside it (DATA_CARD_<stem>.md)")
    c.add_argument("path")
    c.add_argument("--rebuild", required=True, help="the command that rebuilds the file (quoted on the card)")
    c.add_argument("--split", default=None, help="a split file whose conditions the card lists")
    c.add_argument(
        "--note", action="append", default=[], help="a line the card adds (e.g. the grid uncertainty); repeatable"
    )

    m = sub.add_parser("summary", help="print a dataset's summary")
    m.add_argument("path")

    d = sub.add_parser("demo", help="build the default synthetic dataset if missing, then summarise it")
    d.add_argument("--resolution", type=int, default=64)
    d.add_argument("--out", required=True)

    g = sub.add_parser("figure", help="write the synthetic slice figure")
    g.add_argument("--out", default="docs/figures/synthetic_slices.png")
    g.add_argument("--resolution", type=int, default=128)

    v = sub.add_parser("vtk", help="one condition as VTK image data (.vti) for ParaView (needs the vtk extra)")
    v.add_argument("path")
    v.add_argument("--index", type=int, required=True, help="condition index in the file")
    v.add_argument("--out", required=True, help="FILE.vti")
    v.add_argument("--ckpt", "--slice-ckpt", dest="ckpt", default=None, help=argparse.SUPPRESS)

    argv = list(sys.argv[1:] if argv is None else argv)
    # --origin -12,-12,-12 or --angles -10:10:5 (negative values) are values, not options
    takes_negative = ("--origin", "--angles", "--speeds")
    argv = [
        f"{v}={argv[i + 1]}" if v in takes_negative and i + 1 < len(argv) and argv[i + 1].startswith("-") else v
        for i, v in enumerate(argv)
        if not (i > 0 and argv[i - 1] in takes_negative and v.startswith("-"))
    ]
    a = ap.parse_args(argv)
    a.command_line = "python -m surrogates.data " + " ".join(shlex.quote(x) for x in argv)
    return run_cli(lambda: _run(a), f"python -m surrogates.data {a.cmd}")


def _run(a) -> int:
    out = getattr(a, "out", None)
    if out and os.path.isdir(out):  # before hours of solving, not after
        raise IsADirectoryError(errno.EISDIR, f"--out {out}: is a folder; expected the path of the file to write")
    if a.cmd == "synth":
        path, secs = build_synthetic(
            a.out, a.resolution, a.speeds, a.angles, dtype=a.dtype, progress=True, workers=a.workers
        )
        print(f"wrote {path} in {secs:.1f} s")
        print(summarise(path).text())
    elif a.cmd == "rans":
        from .rans.command import run_rans

        return run_rans(a)
    elif a.cmd == "merge":
        from .merge import merge_datasets

        print(merge_datasets(a.paths, a.out, a.on_conflict).text())
        print(summarise(a.out).text())
    elif a.cmd == "import-wakeset":
        from .wakeset import import_wakeset

        origin = tuple(float(v) for v in a.origin.split(",")) if a.origin else None
        if origin is not None and len(origin) != 3:
            raise ValueError(f"--origin: expected x,y,z, got {a.origin!r}")
        path = import_wakeset(
            a.root,
            a.out,
            resolution=a.resolution,
            speed_scale=a.speed_scale,
            domain_m=a.domain,
            origin_m=origin,
            max_distance_voxels=a.max_distance,
            vectors=a.vectors,
            dtype=a.dtype,
            skip_bad=a.skip_bad,
        )
        print(summarise(path).text())
    elif a.cmd == "card":
        import json
        from pathlib import Path

        from .rans.card import write_card

        split = json.loads(Path(a.split).read_text()) if a.split else None
        print(f"wrote {write_card(a.path, a.rebuild, split=split, notes=a.note)}")
    elif a.cmd == "summary":
        print(summarise(a.path).text())
    elif a.cmd == "demo":
        from pathlib import Path

        if not Path(a.out).exists():
            path, secs = build_synthetic(a.out, a.resolution, progress=True, workers=default_workers())
            print(f"built {path} in {secs:.1f} s")
        print(summarise(a.out).text())
    elif a.cmd == "vtk":
        from .paraview import export_condition

        if a.ckpt:
            raise ValueError(
                "--ckpt: a prediction is written by python -m surrogates.inference vtk (same arguments); "
                "python -m surrogates.data vtk writes the truth and hull"
            )
        print(f"wrote {export_condition(a.path, a.index, a.out)}")
    elif a.cmd == "figure":
        from .figures import slice_figure

        print(f"wrote {slice_figure(a.out, a.resolution)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
