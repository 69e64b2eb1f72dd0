"""Which conditions an evaluation scores, and why: every condition rule in one function.

``plan_conditions(options, dataset, provenances)`` returns a :class:`ConditionPlan`:

* ``plan``: the conditions the tables plan on: ``eval.conditions`` (test: those none of the
  evaluated checkpoints trained or validated on) within ``eval.speeds`` / ``eval.angles``;
* ``compare``: the side-by-side set (``eval.compare_split``, thinned evenly to ``compare_max``);
* ``reconstruction``: where fields are scored: the validation conditions when the plan is on
  them (so the reconstruction-vs-utility table pairs the two on the same conditions), else the
  held-out ones; never training conditions;
* ``splits`` per condition for all checkpoints together, and per planner row.

Indices are into the dataset's condition axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evaluation.score.conditions import HELD_OUT, condition_splits, describe, mixed_sources, select_split
from evaluation.score.options import EvalOptions
from evaluation.score.selection import parse_shard, select_conditions


@dataclass(frozen=True)
class ConditionPlan:
    """Condition indices (int arrays) of one run and the splits (str arrays, per condition) they
    were chosen by; ``warnings`` says where the rows trained on other datasets."""

    plan: np.ndarray
    compare: np.ndarray
    reconstruction: np.ndarray
    splits: np.ndarray
    planner_splits: dict[str, np.ndarray]
    conditions: str
    compare_split: str
    warnings: tuple[str, ...]
    shard: slice | None

    @property
    def scored(self) -> np.ndarray:
        """Every condition the run scores (plan, reconstruction and comparison together)."""
        return np.union1d(np.union1d(self.plan, self.reconstruction), self.compare).astype(int)

    @property
    def todo(self) -> np.ndarray:
        """The conditions this process computes (``eval.shard``: every n-th from i)."""
        return self.scored[self.shard] if self.shard else self.scored

    @property
    def comparison_only(self) -> np.ndarray:
        return np.setdiff1d(self.compare, np.union1d(self.plan, self.reconstruction)).astype(int)

    @property
    def reconstruction_label(self) -> str:
        return "val" if self.conditions == "val" else "held-out"

    def split_of(self, planner: str, index: int) -> str:
        return str(self.planner_splits.get(planner, self.splits)[index])


def plan_conditions(options: EvalOptions, dataset, provenances: dict, has_fields: bool, where: str) -> ConditionPlan:
    """The :class:`ConditionPlan` of a run of ``options`` over ``dataset`` (speed, angle, source)
    for rows whose training conditions are ``provenances`` (row name -> provenances);
    ``has_fields``: some row predicts fields (else nothing is reconstructed). ``where`` names the
    dataset in messages."""
    ds = dataset
    warnings = tuple(mixed_sources(provenances)) + tuple(other_source(provenances, ds.source, where))
    every = list({p.path: p for ps in provenances.values() for p in ps}.values())
    splits = condition_splits(every, ds.source, ds.speed, ds.angle)
    planner_splits = {name: condition_splits(ps, ds.source, ds.speed, ds.angle) for name, ps in provenances.items()}
    chosen = options.conditions
    sel = select_conditions(ds.speed, ds.angle, options.speeds, options.angles)
    plan = sel[select_split(splits[sel], chosen)]
    if not len(plan):
        raise ValueError(
            f"eval.conditions={chosen}: none of the {len(sel)} selected conditions of {where} qualifies "
            f"(for the evaluated checkpoints together they are {describe(splits[sel])}); "
            "pick other eval.speeds/eval.angles, checkpoints trained with a held-out split, "
            "or eval.conditions=all to score training conditions, labelled as such"
        )
    compare = np.array([], int)
    if options.compare_train and chosen != options.compare_split and every:
        compare = np.setdiff1d(sel[splits[sel] == options.compare_split], plan)
        cap = options.compare_max
        if cap and len(compare) > cap:  # thinned evenly over the condition grid
            compare = compare[np.linspace(0, len(compare) - 1, cap).round().astype(int)]
    recon_split = ("val",) if chosen == "val" else HELD_OUT
    recon = sel[np.isin(splits[sel], recon_split)] if has_fields else np.array([], int)
    scored = np.union1d(np.union1d(plan, recon), compare)
    return ConditionPlan(
        plan=plan,
        compare=compare,
        reconstruction=recon,
        splits=splits,
        planner_splits=planner_splits,
        conditions=chosen,
        compare_split=options.compare_split,
        warnings=warnings,
        shard=parse_shard(options.shard, len(scored)),
    )


def other_source(provenances: dict, source: str, where: str) -> list[str]:
    """One line per row trained on another data source than the dataset's (a RANS checkpoint of
    one case on another case's truth): fine to score, every condition is new to it, but said."""
    out = []
    for name, ps in provenances.items():
        theirs = sorted({p.source for p in ps})
        if theirs and source not in theirs:
            out.append(
                f"row {name!r} was trained on {', '.join(theirs)}; {where} is {source}: every "
                "condition counts as held out for it"
            )
    return out
