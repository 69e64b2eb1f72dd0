"""A new row kind is one new Source class: the scoring stage, the aggregation and the tables take
it with no other change, and every default of the interface holds."""

import time
from dataclasses import dataclass

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.score.benchmark import BenchmarkSettings, load_records, run_benchmark
from evaluation.report.bins import Bins
from evaluation.score.selection import provenances
from evaluation.score.sources import FIELD, CurrentSource, Source, TruthSource
from evaluation.report.tables import benefit_table
from planning import current_field


@dataclass
class HalfwaySource(Source):
    """A field halfway between current and the truth, with one extra record column."""

    def __post_init__(self):
        self.name, self.fingerprint = self.name or "halfway", self.fingerprint or "halfway-v1"

    def predict(self, speed, angle, resolution, truth, solid):
        t0 = time.perf_counter()
        return 0.5 * (np.asarray(truth) + current_field(truth, solid)), time.perf_counter() - t0

    def record_extras(self, paths, speed, angle, resolution, voxel_m):
        return {"n_members": len(paths)}  # a column the record type declares


def test_a_new_source_class_is_scored_aggregated_and_tabled(small_dataset, tmp_path):
    settings = BenchmarkSettings(dataset=str(small_dataset), n_starts=8)
    sources = [
        CurrentSource(name="current", fingerprint="current", kind="baseline"),
        TruthSource(name="cfd", fingerprint="cfd", kind="baseline"),
        HalfwaySource(),
    ]
    idx = [0, 5, 11]
    run_benchmark(settings, sources, tmp_path, idx, progress=False)
    records = load_records(settings, sources, tmp_path, idx)
    mine = [r for r in records if r.planner == "halfway"]
    assert len(mine) == 3 and all(r.kind == FIELD and r.n_members == r.n_starts == 8 for r in mine)
    agg = Aggregate(records, Bins())
    assert agg.kind["halfway"] == FIELD
    t = benefit_table(agg)
    assert any(c.startswith("halfway ") for c in t.columns)
    # a halfway field plans no worse than current on the truth, and no better than cfd
    e = {p: np.mean([np.mean(agg.by[p][i].energy_j) for i in idx]) for p in ("current", "cfd", "halfway")}
    assert e["cfd"] <= e["halfway"] <= e["current"] + 1e-9


def test_interface_defaults():
    s = HalfwaySource()
    assert s.job_group == "halfway" and s.tie_break_samples == 0
    assert s.checkpoint_files() == [] and s.training_file() is None and s.timing_pipeline() is None
    assert provenances([s]) == {}  # no checkpoint, no recorded conditions to respect
