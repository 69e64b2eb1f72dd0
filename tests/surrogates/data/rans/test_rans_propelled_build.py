"""A propelled build on the fake OpenFOAM: the provenance keys of the self-propelled case (thrust,
the 0-deg drag, the thrust deduction, swirl, the closed bay) and the dataset's copy of them."""

import json

import h5py
import pytest

from surrogates.data.rans.build import run_conditions
from surrogates.data.rans.case import CaseSettings
from surrogates.data.rans.dataset import write_rans_dataset
from surrogates.data.rans.propulsion import Propeller
from tests.rans_fake import foam  # noqa: F401  (the fixture)

PROP = Propeller(gap_m=1.0, thrust_c2=500.0, thrust_c1=20.0, unpropelled_c2=400.0, unpropelled_c1=10.0)


def test_a_propelled_case_records_thrust_drag0_and_thrust_deduction(tmp_path, foam):  # noqa: F811
    settings = CaseSettings(mesh="coarse", propeller=PROP)
    pairs = [(2.0, 0.0), (2.0, 30.0)]
    res = run_conditions(tmp_path / "cases", pairs, settings, workers=1, resolutions=(32,), progress=False)
    assert not res.unfinished
    zero, turned = res.records[(2.0, 0.0)], res.records[(2.0, 30.0)]
    for rec in (zero, turned):
        assert rec["converged"] and rec["swirl"] is True and rec["bay_open"] is False
        assert rec["thrust_n"] == pytest.approx(500 * 4 + 20 * 2)
        assert rec["thrust_deduction"] == pytest.approx(1 - (400 * 4 + 10 * 2) / (500 * 4 + 20 * 2), abs=1e-4)
        assert rec["torque_nm"] > 0 and rec["disk_cells"] >= 24
    assert zero["drag0_n"] == zero["drag_n"]
    # the 30-deg case was solved after the 0-deg one of its speed: it reads that drag
    assert turned["drag0_n"] == zero["drag_n"]
    on_disk = json.loads((tmp_path / "cases" / "coarse" / "U2.000_A30.000" / "provenance.json").read_text())
    assert on_disk["drag0_n"] == zero["drag_n"]
    path, left_out = write_rans_dataset(tmp_path / "p.h5", tmp_path / "cases", pairs, settings, 32)
    assert not left_out
    with h5py.File(path) as f:
        assert f.attrs["source"] == "openfoam-v1912-simpleFoam-kOmegaSST-disk-swirl-layers"
        meta = json.loads(f.attrs["metadata"])
    kept = {(c["speed"], c["angle"]): c for c in meta["conditions"]}
    assert kept[(2.0, 30.0)]["drag0_n"] == zero["drag_n"] and kept[(2.0, 30.0)]["bay_open"] is False
    assert kept[(2.0, 0.0)]["thrust_deduction"] == pytest.approx(zero["thrust_deduction"])


def test_without_an_unpropelled_curve_the_thrust_deduction_is_not_invented():
    assert Propeller(thrust_c2=500.0).thrust_deduction(2.0) is None
    assert PROP.thrust_deduction(2.0) == pytest.approx(1 - 1620 / 2040)


def test_a_build_in_parts_skips_what_earlier_parts_hold_and_refuses_another_case(tmp_path, foam, capsys):  # noqa: F811
    from tests.rans_fake import _cli, _main

    code, out, err = _main(_cli(tmp_path, speeds="2", out="part1.h5"), capsys)
    assert code == 0, err
    # the case folders are gone (a new machine): the next part solves only what part1 lacks
    import shutil

    shutil.rmtree(tmp_path / "cases")
    code, out, err = _main(
        _cli(tmp_path, "--skip-done", str(tmp_path / "part1.h5"), speeds="2,3", out="part2.h5"), capsys
    )
    assert code == 0, err
    assert "--skip-done: 1 conditions already built; 1 to go" in out and "1 of 1 conditions" in out
    assert sorted(foam.runs()) == ["U2.000_A0.000", "U3.000_A0.000"]  # U2 solved once, by part 1
    code, out, err = _main(
        ["merge", str(tmp_path / "part1.h5"), str(tmp_path / "part2.h5"), "--out", str(tmp_path / "all.h5")], capsys
    )
    assert code == 0, err
    code, out, err = _main(
        _cli(tmp_path, "--skip-done", str(tmp_path / "all.h5"), speeds="2,3", out="part3.h5"), capsys
    )
    assert code == 0 and "nothing to build" in out and not (tmp_path / "part3.h5").exists()
    # a part of another case (here: other residual target) is refused, naming the field
    code, out, err = _main(
        _cli(tmp_path, "--skip-done", str(tmp_path / "all.h5"), "--residual", "1e-3", speeds="2,3", out="part4.h5"),
        capsys,
    )
    assert code != 0 and "metadata.case differs" in err and "residual" in err


def test_a_solution_of_another_thrust_is_a_restart_but_not_of_another_disk():
    from dataclasses import asdict, replace

    from surrogates.data.rans.records import mismatch
    from surrogates.data.rans.restart import restart_key

    ident = {"mesh": "medium", "propeller": asdict(PROP)}
    other_thrust = {"mesh": "medium", "propeller": asdict(replace(PROP, thrust_c2=PROP.thrust_c2 * 1.2, thrust_c1=0.0))}
    other_gap = {"mesh": "medium", "propeller": asdict(replace(PROP, gap_m=1.5))}
    assert mismatch(other_thrust, ident) is not None  # another case...
    assert mismatch(restart_key(other_thrust), restart_key(ident)) is None  # ...but a start field for it
    assert "gap_m" in mismatch(restart_key(other_gap), restart_key(ident))
    assert restart_key({"mesh": "medium", "propeller": None}) == {"mesh": "medium", "propeller": None}


def test_the_disk_region_holds_a_cell_centre_on_a_coarser_background():
    from surrogates.data.rans.case import DOMAIN_M, MESHES, mesh_values

    def region(n):
        v = mesh_values(0.0, MESHES["medium"], propeller=PROP, background=n)
        return float(v["DISK_P2"].split()[0]) - float(v["DISK_P1"].split()[0]), float(v["DISK_R"])

    assert region(32) == pytest.approx((0.6, 0.775))  # the dataset's mesh as it always was
    for n in (18, 24):
        length, radius = region(n)
        assert length >= DOMAIN_M / n / 8 and radius >= DOMAIN_M / n / 8  # wider than a wake-level cell
