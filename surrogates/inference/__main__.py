"""Command line: ``python -m surrogates.inference vtk DATASET --index I --out FILE.vti
--slice-ckpt S --ckpt V [--impose-slices] [--symmetry z,y] [--precision bf16-mixed] [--device cuda]``."""

from __future__ import annotations

import argparse
import sys

from ..cli import run_cli
from .settings import InferenceSettings


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m surrogates.inference", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    v = sub.add_parser("vtk", help="one condition's truth, prediction and difference as .vti (needs the vtk extra)")
    v.add_argument("path", help="dataset file")
    v.add_argument("--index", type=int, required=True, help="condition index in the file")
    v.add_argument("--out", required=True, help="FILE.vti")
    v.add_argument("--slice-ckpt", required=True, help="the pipeline's slice-model checkpoint")
    v.add_argument("--ckpt", required=True, help="3D-model checkpoint")
    InferenceSettings.add_flags(v)
    a = ap.parse_args(sys.argv[1:] if argv is None else argv)

    def run():
        from .paraview import export_prediction

        settings = InferenceSettings.from_flags(a)
        print(f"wrote {export_prediction(a.path, a.index, a.out, a.slice_ckpt, a.ckpt, settings)}")

    return run_cli(run, f"python -m surrogates.inference {a.cmd}")


if __name__ == "__main__":
    sys.exit(main())
