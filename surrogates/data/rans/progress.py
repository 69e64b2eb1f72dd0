"""The rebuild's progress bar: conditions done, and what each running case is doing."""

from __future__ import annotations

from pathlib import Path

from .conditions import condition_name


def progress_bar(progress: bool, total: int, mesh: str):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=f"rans {mesh}", unit="cond")


def update_progress(bar, root: Path, pairs, running: dict) -> None:
    """Conditions done, and the iteration and worst initial residual of the cases this build solves."""
    if bar is None:
        return
    bar.n = sum((root / condition_name(s, a) / "provenance.json").exists() for s, a in pairs)
    parts = []
    for key in running:
        infos = sorted((root / condition_name(*key)).glob("postProcessing/solverInfo/*/solverInfo.dat"))
        try:
            last = infos[-1].read_text().splitlines()[-1].split()
            vals = [float(v) for v in last[1:] if _floatish(v)]
            parts.append(f"{condition_name(*key)} it {last[0]} residual {max(vals[:-1] or [0]):.1e}")
        except (OSError, IndexError, ValueError):
            parts.append(f"{condition_name(*key)} meshing")
    bar.set_postfix_str("; ".join(parts))
    bar.refresh()


def _floatish(v: str) -> bool:
    try:
        float(v)
        return "e" in v or "." in v
    except ValueError:
        return False
