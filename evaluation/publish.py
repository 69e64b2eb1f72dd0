"""``python -m evaluation.publish REPORT --study STUDY --label LABEL``: a report's tables into the
docs' results, so that a results file is written by a command, never copied by hand.

REPORT is one report folder of ``evaluate.py`` (``<run>/report/<group>/``: ``tables/*.csv``,
``summary.md``, ``run.json``). Each table ``tables/<t>.csv`` (all of them, or ``--tables t1,t2``)
goes to ``docs/results/<STUDY>/<LABEL>_<t>.csv``, with ``<LABEL>_summary.md`` and
``<LABEL>_run.json`` beside them (the run's conditions, resolution and hardware travel with the
numbers). Written atomically; an existing file is kept unless ``--force``.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from surrogates.atomic import atomic_write_text
from surrogates.cli import run_cli

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


def publish(
    report: str | Path,
    study: str,
    label: str,
    tables: list[str] | None = None,
    root: str | Path = "docs/results",
    force: bool = False,
) -> list[Path]:
    """Copy the report's tables, summary and run record to ``root/study/label_*``; returns the
    files written. ValueError / FileNotFoundError name the folder, file or argument at fault."""
    report = Path(report)
    for what, value in (("--study", study), ("--label", label)):
        if not NAME.match(value or ""):
            raise ValueError(f"{what} {value!r}: expected letters, digits and _ . + - (a name, not a path)")
    tables_dir = report / "tables"
    if not tables_dir.is_dir():
        raise FileNotFoundError(f"{report}: no tables/ folder; expected an evaluate.py report folder")
    names = tables or sorted(p.stem for p in tables_dir.glob("*.csv"))
    sources = [(tables_dir / f"{t}.csv", f"{label}_{t}.csv") for t in names]
    sources += [(report / "summary.md", f"{label}_summary.md"), (report / "run.json", f"{label}_run.json")]
    missing = [str(src) for src, _ in sources if not src.is_file()]
    if missing:
        raise FileNotFoundError(f"{missing[0]}: not found in the report (tables there: {', '.join(names) or 'none'})")
    out_dir = Path(root) / study
    taken = [str(out_dir / dst) for _, dst in sources if (out_dir / dst).exists()]
    if taken and not force:
        raise FileExistsError(f"{taken[0]}: exists; --force replaces the published files")
    out_dir.mkdir(parents=True, exist_ok=True)
    return [atomic_write_text(out_dir / dst, src.read_text()) for src, dst in sources]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m evaluation.publish", description=__doc__.split("\n\n")[0])
    ap.add_argument("report", help="an evaluate.py report folder: <run>/report/<group>")
    ap.add_argument("--study", required=True, help="the results folder: docs/results/<study>/")
    ap.add_argument("--label", required=True, help="the files' prefix, e.g. rans110_128_test")
    ap.add_argument("--tables", default=None, help="comma-separated table names (default: every tables/*.csv)")
    ap.add_argument("--root", default="docs/results")
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)

    def run():
        tables = [t.strip() for t in a.tables.split(",") if t.strip()] if a.tables else None
        for p in publish(a.report, a.study, a.label, tables, a.root, a.force):
            print(p)

    return run_cli(run, "python -m evaluation.publish")


if __name__ == "__main__":
    sys.exit(main())
