"""studies.open_bay: the open-bay solves beside the closed ones, and the verdict against the GCI."""

import json

import pytest

from studies.open_bay import bay_rows, saving_gci
from tests.studies.test_turbulence_model import _case


def _gci(path, pct):
    path.write_text(
        f"speed_m_s,angle_deg,quantity,gci_dataset_pct\n2.0,0.0,drag_n,2.2\n2.0,0.0,cfd_saving_pct_128,{pct}\n"
    )
    return path


def _bay(root, slow, bay_open):
    _case(root, 2.0, 1000.0 if not bay_open else 1030.0, slow)
    p = root / "medium" / "U2.000_A0.000" / "provenance.json"
    prov = json.loads(p.read_text())
    prov.update(bay_open=bay_open, convergence="time-average" if bay_open else "residuals")
    p.write_text(json.dumps(prov))
    return root


def test_the_bay_stays_closed_when_the_saving_moves_inside_its_gci_and_opens_beyond_it(tmp_path):
    closed = _bay(tmp_path / "closed", 0.8, False)
    same = _bay(tmp_path / "same", 0.8, True)
    rows = bay_rows(closed, same, _gci(tmp_path / "g.csv", 5.5), 2.0, [0.0])
    assert [r["model"] for r in rows] == ["closed", "open"]
    assert rows[0]["cfd_saving_pct_128"] > 0  # the slower streak gives the planner something
    assert rows[1]["saving_change_pct"] == pytest.approx(0.0, abs=1e-9) and rows[1]["drag_change_pct"] == 3.0
    assert rows[1]["convergence"] == "time-average" and not rows[0]["keep_open"]

    other = _bay(tmp_path / "other", 0.6, True)  # a deeper streak: a larger saving
    rows = bay_rows(closed, other, tmp_path / "g.csv", 2.0, [0.0])
    assert abs(rows[1]["saving_change_pct"]) > 5.5 and rows[1]["beyond_gci"] and rows[0]["keep_open"]


def test_a_heading_missing_from_the_gci_table_is_named(tmp_path):
    g = _gci(tmp_path / "g.csv", 5.5)
    assert saving_gci(g, 2.0, 0.0) == 5.5
    with pytest.raises(ValueError, match="no cfd_saving_pct_128 row at 2 m/s, 30 deg"):
        saving_gci(g, 2.0, 30.0)
