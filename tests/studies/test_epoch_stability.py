import math
from pathlib import Path

import pytest

from studies.epoch_stability import epoch_stability, main, read_scores, split_run_epoch

DOCS = Path(__file__).resolve().parents[2] / "docs" / "results"


def write_csv(path, rows, column="energy benefit %"):
    path.write_text("checkpoint,PSNR (dB)," + column + "\n" + "".join(f"{n},30,{v}\n" for n, v in rows))
    return path


def test_split_run_epoch():
    assert split_run_epoch("patchgan_2026-12-18_16-35-26_vm-5013_epoch0003-step000880") == (
        "patchgan_2026-12-18_16-35-26_vm-5013",
        3,
    )
    assert split_run_epoch("sa_epoch12") == ("sa", 12)
    assert split_run_epoch("seeds01_epoch0007.risk_q90") == ("seeds01.risk_q90", 7)
    assert split_run_epoch("seeds01_epoch0007.expected_energy") == ("seeds01.expected_energy", 7)
    assert split_run_epoch("patchgan") is None
    assert split_run_epoch("current") is None


def test_statistics_over_the_tail_only():
    scores = {"a": {0: 10.0, 1: 20.0, 2: 90.0, 3: 80.0, 4: 84.0}, "b": {0: 50.0, 3: 60.0}, "c": {0: 1.0, 1: 2.0}}
    out = {s.run: s for s in epoch_stability(scores, from_epoch=2)}
    assert set(out) == {"a", "b"}  # c has no epoch >= 2
    a = out["a"]
    assert a.epochs == (0, 1, 2, 3, 4) and a.values[:2] == (10.0, 20.0)
    assert a.mean == pytest.approx((90 + 80 + 84) / 3)
    assert a.sd == pytest.approx(
        math.sqrt(((90 - 84.6667) ** 2 + (80 - 84.6667) ** 2 + (84 - 84.6667) ** 2) / 2), rel=1e-4
    )
    assert (a.worst, a.worst_epoch, a.largest_drop) == (80.0, 3, -10.0)
    b = out["b"]
    assert b.mean == 60.0 and math.isnan(b.sd) and b.largest_drop == 0.0


def test_nan_score_refused():
    with pytest.raises(ValueError, match=r"run 'a': no finite score at epoch\(s\) \[1\]"):
        epoch_stability({"a": {0: 1.0, 1: float("nan")}})


def test_shipped_warm_study_rows_give_the_documented_figures():
    """docs/findings.md quotes these for the adversarial warm-up runs (held-out, 64^3)."""
    stats = {
        s.run[-7:]: s
        for s in epoch_stability(
            read_scores(
                DOCS
                / "2026-12-18-an-adversarial-warm-up-steadies-the-averaged"
                / "warm_study_reconstruction_vs_utility.csv",
                "energy benefit %",
            )
        )
    }
    s0, s1 = stats["vm-5013"], stats["vm-5014"]
    assert (round(s0.mean, 1), round(s0.sd, 1), round(s0.worst, 1), s0.worst_epoch) == (88.2, 2.5, 83.3, 5)
    assert (round(s1.mean, 1), round(s1.sd, 1), round(s1.worst, 1), s1.worst_epoch) == (86.9, 4.9, 77.0, 3)


def test_perceptual_ablation_rows_give_the_documented_figures():
    """docs/findings.md ("A perceptual term on the project's flow encoder") quotes these: the
    last-epoch benefit of the two seeds with the term off (vm-2219, vm-2707) and on (vm-2220,
    vm-2708), held out at 64^3, and the reconstruction that the term improves for both seeds."""
    scores = read_scores(
        DOCS / "2026-12-24-a-perceptual-term-on-the-project-s" / "abl41_table_reconstruction_vs_utility.csv",
        "energy benefit %",
    )
    last = {run[-7:]: round(epochs[11], 1) for run, epochs in scores.items() if run.startswith("patchgan_")}
    assert last == {"vm-2219": 93.8, "vm-2707": 90.0, "vm-2220": 92.1, "vm-2708": 92.1}
    mse = read_scores(
        DOCS / "2026-12-24-a-perceptual-term-on-the-project-s" / "abl41_table_reconstruction_vs_utility.csv", "MSE"
    )
    m = {run[-7:]: epochs[11] for run, epochs in mse.items() if run.startswith("patchgan_")}
    assert m["vm-2220"] < m["vm-2219"] and m["vm-2708"] < m["vm-2707"]


def test_bad_csv_names_file_and_field(tmp_path, capsys):
    p = write_csv(tmp_path / "t.csv", [("run_epoch0001", "50")], column="MSE")
    with pytest.raises(ValueError, match=r"t.csv: no field 'energy benefit %'"):
        read_scores(p, "energy benefit %")
    p = write_csv(tmp_path / "u.csv", [("run_epoch0001", "n/a")])
    with pytest.raises(
        ValueError, match=r"u.csv: field 'energy benefit %' of row 'run_epoch0001' is 'n/a'; expected a number"
    ):
        read_scores(p, "energy benefit %")
    p = write_csv(tmp_path / "v.csv", [("patchgan", "50")])
    assert main([str(p)]) == 2
    assert "no row named <run>_epochNNNN" in capsys.readouterr().err


def test_cli_prints_both_tables(tmp_path, capsys):
    p = write_csv(
        tmp_path / "r.csv",
        [
            ("x_epoch0000-step000220", "40"),
            ("x_epoch0003-step000880", "80"),
            ("x_epoch0004-step001100", "90"),
            ("y_epoch0003-step000880", "70"),
            ("y_epoch0004-step001100", "72"),
            ("current", "0"),
        ],
    )
    assert main([str(p)]) == 0
    out = capsys.readouterr().out
    assert "| 0 | 40.0 |  |" in out
    assert "| x | 85.0 | 7.1 | 80.0 (3) | 0.0 |" in out
    assert "largest difference between the runs' means over epochs 3+: 14.0" in out


@pytest.mark.parametrize(
    "data,match",
    [
        (
            b"checkpoint,energy benefit %\nrun_epoch0001,5\nrun_epoch0002\n",
            "line 3 has 1 fields where the header has 2",
        ),
        (b"checkpoint,energy benefit %\nrun_epoch0001,5,7\n", "line 2 has 3 fields"),
        (bytes(range(256)), "not UTF-8 text"),
        (b"checkpoint,energy benefit %\n" + b"x" * 200000 + b",1\n", "not a readable CSV"),
    ],
)
def test_damaged_csvs_are_one_named_error(tmp_path, data, match):
    from studies.epoch_stability import read_scores

    p = tmp_path / "t.csv"
    p.write_bytes(data)
    with pytest.raises(ValueError, match=match):
        read_scores(p, "energy benefit %")
