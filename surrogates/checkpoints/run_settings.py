"""How a shipped 3D checkpoint is meant to be run: its slice model and inference settings.

A file beside the checkpoint (``inference.json`` for ``model.ckpt``, ``<stem>.inference.json``
otherwise) says which slice model it pairs with (a path relative to that file), whether the slice
model's planes are set into the volume (``impose_slices``), which mirror planes are averaged in
(``symmetry``) and on what the choice was made (``chosen_on``). ``evaluate.py`` uses it for the
checkpoint's row unless ``slice_ckpt`` / ``eval.impose_slices`` / ``eval.symmetry`` are given,
and the report says which settings each row ran with. Plain JSON: nothing is unpickled.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_write_text, read_json_object
from ..symmetry import symmetry_names


@dataclass(frozen=True)
class RunSettings:
    """``slice_ckpt`` (absolute path or None), ``impose_slices``, ``symmetry`` (mirror planes),
    ``chosen_on`` (the conditions the settings were chosen on, for the card and the report)."""

    slice_ckpt: str | None = None
    impose_slices: bool = False
    symmetry: tuple[str, ...] = ()
    chosen_on: str = ""


def settings_path(ckpt: str | Path) -> Path:
    ckpt = Path(ckpt)
    return ckpt.with_name("inference.json" if ckpt.stem == "model" else f"{ckpt.stem}.inference.json")


def read_run_settings(ckpt: str | Path) -> RunSettings | None:
    """The run settings shipped beside ``ckpt``, or None when it has none; ValueError naming the
    file and field when the file is malformed."""
    path = settings_path(ckpt)
    if not path.is_file():
        return None
    raw = read_json_object(path, f"the run settings of {Path(ckpt).name}")
    unknown = sorted(set(raw) - {"slice_ckpt", "impose_slices", "symmetry", "chosen_on"})
    if unknown:
        raise ValueError(
            f"{path}: field {unknown[0]!r} unknown; expected slice_ckpt, impose_slices, symmetry, chosen_on"
        )
    slice_ckpt = raw.get("slice_ckpt")
    if slice_ckpt is not None:
        if not isinstance(slice_ckpt, str) or not slice_ckpt:
            raise ValueError(f"{path}: field 'slice_ckpt' is {slice_ckpt!r}; expected a path relative to this file")
        resolved = (path.parent / slice_ckpt).resolve()
        if not resolved.is_file():
            raise FileNotFoundError(f"{path}: field 'slice_ckpt' names {resolved}, which does not exist")
        slice_ckpt = str(resolved)
    impose = raw.get("impose_slices", False)
    if not isinstance(impose, bool):
        raise ValueError(f"{path}: field 'impose_slices' is {impose!r}; expected true or false")
    symmetry = symmetry_names(raw.get("symmetry") or [], f"{path}: field 'symmetry'")
    chosen = raw.get("chosen_on", "")
    if not isinstance(chosen, str):
        raise ValueError(f"{path}: field 'chosen_on' is {chosen!r}; expected a sentence")
    return RunSettings(slice_ckpt, impose, symmetry, chosen)


def write_run_settings(ckpt: str | Path, settings: RunSettings) -> Path:
    """Write ``settings`` beside ``ckpt`` (atomically), the slice model relative to it."""
    path = settings_path(ckpt)
    rel = None
    if settings.slice_ckpt is not None:
        import os

        rel = os.path.relpath(Path(settings.slice_ckpt).resolve(), path.parent.resolve())
    body = {
        "slice_ckpt": rel,
        "impose_slices": settings.impose_slices,
        "symmetry": list(settings.symmetry),
        "chosen_on": settings.chosen_on,
    }
    atomic_write_text(path, json.dumps(body, indent=1) + "\n")
    return path


def card_lines(settings: RunSettings | None) -> list[str]:
    """The model card's lines on how the checkpoint is run."""
    if settings is None:
        return [
            "* Run with: the default slice model (`slice_ckpt`), its own planes, no mirror planes (no inference.json)."
        ]
    parts = [
        f"slice model `{settings.slice_ckpt}`" if settings.slice_ckpt else "the default slice model",
        "the slice model's planes set into the volume" if settings.impose_slices else "its own planes",
        f"mirror planes {', '.join(settings.symmetry)} averaged in" if settings.symmetry else "no mirror planes",
    ]
    return [
        f"* Run with ({settings_path('model.ckpt').name}): "
        + "; ".join(parts)
        + (f" (chosen on {settings.chosen_on})" if settings.chosen_on else "")
        + "."
    ]
