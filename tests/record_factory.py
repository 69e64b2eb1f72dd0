"""Records made by hand for tests of the reports: every field the type declares, defaulted."""

from evaluation.score.records import Record


def make_record(planner, index, speed, angle, energy_j, kind="field", **columns) -> Record:
    """A record of ``len(energy_j)`` starts; ``columns`` override any default column."""
    K = len(energy_j)
    entry = {
        "planner": planner,
        "kind": kind,
        "index": index,
        "speed": speed,
        "angle": angle,
        "starts": [[0, 0, k] for k in range(K)],
        "energy_j": list(energy_j),
        "length_m": [1.0] * K,
        "high_velocity_cells": [0] * K,
        "turbulent_cells": [0] * K,
        "collision": [False] * K,
        "planned_cost_j": list(energy_j),
        "search_seconds": 0.0,
        "field_seconds": 0.0,
        "queue": "heap",
    }
    entry.update(columns)
    return Record.from_entry(entry)
