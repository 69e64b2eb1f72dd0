"""Should a user take the surrogate's route over ``current``'s? The calibrated interval decides.

For an ensemble row with a split-conformal scale q (:mod:`evaluation.report.conformal`, fitted on
the validation conditions), the route from start k has the calibrated upper bound
centre_k + q x scale_k (J) on its true energy. A condition is **trusted** when the mean of those
upper bounds over its K starts lies below the mean true energy of ``current``'s routes from the
same starts: even the pessimistic reading of the members says the wake-aware routes beat the
current-only ones there. Reported per angle bin: trusted conditions, and how often a trusted
condition was right (its routes' mean true energy below ``current``'s), the precision a user
relying on the column gets.

``current``'s energy is taken on the truth, as every benefit in the report is: the column asks
whether the surrogate's bound clears the baseline the benefit is measured against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evaluation.report.aggregate import Aggregate
from evaluation.report.conformal import ConformalScale, centre_and_scale, fit_scale, normalised_residuals
from evaluation.report.table import Table


@dataclass(frozen=True)
class Trust:
    """Per held-out condition (n,): ``trusted`` and ``beats_current`` (the truth's verdict)."""

    trusted: np.ndarray
    beats_current: np.ndarray

    def summary(self, mask: np.ndarray | None = None) -> str:
        t = self.trusted if mask is None else self.trusted[mask]
        b = self.beats_current if mask is None else self.beats_current[mask]
        if not t.any():
            return f"0/{t.size} trusted"
        return f"{int(t.sum())}/{t.size} trusted, {int((t & b).sum())} right"


def condition_trust(members: np.ndarray, true: np.ndarray, current: np.ndarray, scale: ConformalScale) -> Trust:
    """members (n, M, K) J of the chosen routes on each member, true (n, K) J their energy on the
    truth, current (n, K) J ``current``'s from the same starts -> :class:`Trust`."""
    centre, spread = centre_and_scale(members)
    upper = centre + scale.quantile * spread
    cur = np.asarray(current, float).mean(1)
    return Trust(upper.mean(1) < cur, np.asarray(true, float).mean(1) < cur)


def calibrated_trust(calibration: Aggregate, held_out: Aggregate, level: float = 0.9) -> dict[str, Trust]:
    """Row -> :class:`Trust` on ``held_out``'s conditions, for every ensemble row with member
    energies on both aggregates (q fitted on ``calibration`` only)."""
    from evaluation.report.uncertainty import member_energies

    out = {}
    for p in held_out.surrogates():
        cal, held = member_energies(calibration, p), member_energies(held_out, p)
        if cal is None or held is None:
            continue
        c, s = centre_and_scale(cal[0])
        scale = fit_scale(normalised_residuals(c, s, cal[1]), level)
        out[p] = condition_trust(held[0], held[1], held_out.values("current", "energy_j"), scale)
    return out


def trust_table(held_out: Aggregate, trust: dict[str, Trust], level: float = 0.9) -> Table | None:
    if not trust:
        return None
    cols = [(held_out.bins.angle_label(ai), held_out.abin == ai) for ai in range(held_out.bins.shape[1])]
    cols = [(lab, m) for lab, m in cols if m.any()] + [("all angles", np.ones(len(held_out.conditions), bool))]
    t = Table(
        f"Trust: held-out conditions where the calibrated {100 * level:g} % upper bound "
        "of the route energy (mean over starts) lies below current's; right = the "
        "routes' true mean energy is below current's too",
        ["row"]
        + [f"{lab} ({int(m.sum())} cond.)" for lab, m in cols]
        + ["precision when trusted %", "conditions beating current %"],
    )
    for p, tr in trust.items():
        prec = (
            100 * float((tr.trusted & tr.beats_current).sum() / tr.trusted.sum()) if tr.trusted.any() else float("nan")
        )
        t.rows.append([p] + [tr.summary(m) for _, m in cols] + [prec, 100 * float(tr.beats_current.mean())])
    return t
