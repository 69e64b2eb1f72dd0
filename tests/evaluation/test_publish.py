"""evaluation.publish: a report's tables land in docs/results/<study>/ under the label, whole."""

import json

import pytest

from evaluation.publish import main, publish


def _report(tmp_path):
    rep = tmp_path / "run" / "report" / "patchgan"
    (rep / "tables").mkdir(parents=True)
    (rep / "tables" / "headline.csv").write_text("row,energy\ncfd,1.0\n")
    (rep / "tables" / "table_energy_j.csv").write_text("bin,cfd\n0-15,2.0\n")
    (rep / "summary.md").write_text("# summary\nMeasured on 2-core AMD EPYC.\n")
    (rep / "run.json").write_text(json.dumps({"resolution": 128}))
    return rep


def test_every_table_summary_and_run_record_are_published(tmp_path):
    rep = _report(tmp_path)
    out = publish(rep, "my-study", "rans_128_test", root=tmp_path / "results")
    names = sorted(p.name for p in out)
    assert names == [
        "rans_128_test_headline.csv",
        "rans_128_test_run.json",
        "rans_128_test_summary.md",
        "rans_128_test_table_energy_j.csv",
    ]
    assert (tmp_path / "results" / "my-study" / "rans_128_test_headline.csv").read_text() == "row,energy\ncfd,1.0\n"


def test_chosen_tables_only_and_existing_files_are_kept(tmp_path):
    rep = _report(tmp_path)
    root = tmp_path / "results"
    out = publish(rep, "s", "l", tables=["headline"], root=root)
    assert sorted(p.name for p in out) == ["l_headline.csv", "l_run.json", "l_summary.md"]
    with pytest.raises(FileExistsError, match="l_headline.csv"):
        publish(rep, "s", "l", tables=["headline"], root=root)
    (rep / "tables" / "headline.csv").write_text("row,energy\ncfd,3.0\n")
    publish(rep, "s", "l", tables=["headline"], root=root, force=True)
    assert "3.0" in (root / "s" / "l_headline.csv").read_text()


def test_bad_inputs_are_named_and_write_nothing(tmp_path, capsys):
    rep = _report(tmp_path)
    root = tmp_path / "results"
    assert main([str(rep), "--study", "s", "--label", "l", "--tables", "nope", "--root", str(root)]) == 2
    assert "nope.csv" in capsys.readouterr().err and not root.exists()
    assert main([str(rep), "--study", "../up", "--label", "l", "--root", str(root)]) == 2
    assert "--study" in capsys.readouterr().err
    assert main([str(tmp_path), "--study", "s", "--label", "l", "--root", str(root)]) == 2
    assert "no tables/ folder" in capsys.readouterr().err
