"""The source paper's published numbers, in one place (RANS CFD at 128^3; docs/evaluation.md).

Used by the calibration of the synthetic wakes (``studies.calibrate``) and by the
paper-comparison table of every report (``evaluation.report.summary``).
"""

from __future__ import annotations

# Paper, table "Performance benefit of full RANS CFD wake knowledge" (positive = CFD better for
# energy and high-velocity cells; increase for length and turbulent cells), in %.
PAPER = {
    ("0.3-1.0", "0-15"): (7.3, 4.3, 19.2, 52.2),
    ("0.3-1.0", "45-50"): (12.5, 8.5, 68.1, 37.3),
    ("1.0-2.0", "0-15"): (7.1, 2.5, 7.7, 58.8),
    ("1.0-2.0", "45-50"): (11.8, 8.2, 77.8, 28.6),
    ("2.0-4.0", "0-15"): (7.1, 2.6, 29.0, 50.0),
    ("2.0-4.0", "45-50"): (11.7, 8.4, 73.4, 25.6),
    ("4.0-5.0", "0-15"): (7.1, 2.7, 25.2, 41.0),
    ("4.0-5.0", "45-50"): (12.1, 8.0, 69.8, 19.2),
}
COLUMNS = ("energy saving", "length increase", "high-velocity cells saved", "turbulent cells increase")
PAPER_SPEED_GROUPS = {"0.3-1.0": (0,), "1.0-2.0": (1,), "2.0-4.0": (2, 3), "4.0-5.0": (4,)}
PAPER_ANGLE_BIN = {"0-15": 0, "45-50": 3}

# The same table's ranges as the paper's text states them, for the report's comparison
CFD_ENERGY_SAVING = "7.1-7.3 % at 0-15 deg rising to 11.7-12.5 % at 45-50 deg (5.7-12.5 % over all bins)"
CFD_HIGH_VELOCITY = "down by up to 77.8 %"
CFD_LENGTH = "+2 to +8.5 %"
CFD_TURBULENT = "+14 to +59 %"
# Benefit recovered by the paper's surrogates in its hardest bin (4-5 m/s, 45-50 deg), energy
SURROGATE_BENEFIT_HARDEST_BIN = "45-60 % (PatchGAN 44.9 %, 2D3DGAN-SA 47.1 % energy)"
# The path approximators' energy against the current-only A* (table "Energy expenditure", all
# 20 speed x angle cells). The text says CFD_NN spends 9.96-13.22 % more; in the table those are
# Current_NN's figures, and CFD_NN is within a few percent of current (mostly below it).
PATH_NN_ENERGY_VS_CURRENT = {
    "cfd_nn": "-3.38 to +0.30 % (table; the text's +9.96 to +13.22 % is the table's Current_NN column)",
    "current_nn": "+8.48 to +13.22 %",
}
