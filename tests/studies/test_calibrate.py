import pytest

from evaluation.report.bins import Bins
from studies.calibrate import PAPER, calibrate, report, required_within
from evaluation.report.aggregate import Aggregate
from tests.record_factory import make_record


def _records(energy_saving, hv_saved=0.5):
    """Fake benchmark records: cfd saves ``energy_saving(angle)`` of current's energy."""
    recs, idx = [], 0
    for speed in (0.5, 1.5, 2.5, 3.5, 4.5):
        for angle in (0, 5, 10, 20, 35, 45, 50):
            cur = {"length_m": [100.0] * 4, "high_velocity_cells": [4] * 4, "turbulent_cells": [10] * 4}
            cfd = {
                "length_m": [103.0] * 4,
                "high_velocity_cells": [4 * (1 - hv_saved)] * 4,
                "turbulent_cells": [14] * 4,
            }
            recs += [
                make_record("current", idx, speed, angle, [100.0] * 4, "baseline", **cur),
                make_record("cfd", idx, speed, angle, [100.0 * (1 - energy_saving(angle))] * 4, "baseline", **cfd),
            ]
            idx += 1
    return recs


def test_report_compares_with_the_paper_and_judges_the_criteria():
    text, v = report(Aggregate(_records(lambda a: 0.07 if a < 15 else 0.12), Bins()))
    assert v == {
        "signs_match_everywhere": True,
        "energy_within_30pct_bins": 8,
        "representative_bins_with_data": 8,
        "energy_within_30pct_ok": True,
        "energy_rises_with_angle_every_speed": True,
    }
    # the paper's value, ours and the ratio side by side
    assert "7.3 |    7.0 |  0.96" in text and "12.5 |   12.0 |  0.96" in text
    # too little saving at high angle: energy out of range, no rise with angle
    _, v = report(Aggregate(_records(lambda a: 0.07 if a < 15 else 0.05), Bins()))
    assert (
        v["energy_within_30pct_bins"] == 4
        and not v["energy_within_30pct_ok"]
        and not v["energy_rises_with_angle_every_speed"]
    )
    # a sign the wrong way round anywhere fails the sign criterion
    _, v = report(Aggregate(_records(lambda a: 0.07 if a < 15 else 0.12, hv_saved=-0.2), Bins()))
    assert not v["signs_match_everywhere"]


def test_required_share_for_subsets():
    assert required_within(8) == 6 and required_within(4) == 3 and required_within(2) == 2
    assert len(PAPER) == 8


@pytest.mark.slow
def test_calibrated_defaults_meet_the_criteria_at_64():
    # 2 speeds x 5 angles of the paper's bins at 64^3 with the generator's defaults
    text, v, secs = calibrate(64, "1.5:4.5:3.0", "0,5,10,45,50", {}, n_jobs=1)
    assert v["signs_match_everywhere"], text
    assert v["representative_bins_with_data"] == 4 and v["energy_within_30pct_bins"] >= 3, text
    assert v["energy_rises_with_angle_every_speed"], text


def test_command_line_refuses_bad_parameters(tmp_path, capsys):
    from studies.calibrate import main

    assert main(["--param", "wake_widht_m=5"]) == 2
    assert "unknown parameter" in capsys.readouterr().err
    assert main(["--param", "wake_width_m=wide"]) == 2
    assert "expected name=number" in capsys.readouterr().err
    existing = tmp_path / "d.h5"
    existing.write_bytes(b"")
    assert main(["--dataset", str(existing), "--param", "wake_width_m=5"]) == 2
    assert "would not change it" in capsys.readouterr().err


def test_an_existing_dataset_is_calibrated_on_the_asked_subset_and_grid(tiny_dataset):
    from studies.calibrate import calibrate

    with pytest.raises(ValueError, match=r"a 32\^3 file, but --resolution 64"):
        calibrate(64, "1", "0", {}, dataset=str(tiny_dataset), n_jobs=1)
    with pytest.raises(ValueError, match="--param: has no effect"):
        calibrate(32, "1", "0", {"wake_width_m": 5.0}, dataset=str(tiny_dataset), n_jobs=1)
    with pytest.raises(ValueError, match="no condition of the dataset matches"):
        calibrate(32, "4", "0", {}, dataset=str(tiny_dataset), n_jobs=1)
