"""The paper's turbulence model as a case option: realizableKE with standard wall functions,
written from the kOmegaSST template without changing it, and never mixed with kOmegaSST cases."""

import re

import pytest

from surrogates.data.rans import case, records
from surrogates.data.rans.conditions import solver_name


def _flow(tmp_path, turbulence):
    settings = case.CaseSettings(mesh="medium", turbulence=turbulence)
    mesh = case.write_mesh_case(tmp_path / "mesh", 0.0, settings)
    (mesh / "constant" / "polyMesh").mkdir()
    return case.write_flow_case(tmp_path / turbulence, mesh, 2.0, 0.0, settings), settings


def test_realizable_ke_case_has_epsilon_and_standard_wall_functions(tmp_path):
    digest = records.template_digest()
    flow, _ = _flow(tmp_path, "realizableKE")
    assert "RASModel realizableKE;" in (flow / "constant" / "turbulenceProperties").read_text()
    assert not (flow / "0" / "omega").exists()
    eps = (flow / "0" / "epsilon").read_text()
    assert "epsilonWallFunction" in eps and "[0 2 -3 0 0 0 0]" in eps
    fs = case.freestream(2.0)
    value = float(re.search(r"internalField\s+uniform\s+([0-9.eE+-]+);", eps).group(1))
    assert value == pytest.approx(case.C_MU * fs["k"] * fs["omega"], rel=1e-5)  # the same inflow as kOmegaSST's
    assert "nutkWallFunction" in (flow / "0" / "nut").read_text()
    for f in ("system/fvSchemes", "system/fvSolution"):
        text = (flow / f).read_text()
        assert "omega" not in text and "epsilon" in text, f
    assert records.template_digest() == digest  # the template, every case's identity, is untouched


def test_the_default_case_is_the_template_s_and_the_models_never_share_an_identity(tmp_path):
    flow, sst = _flow(tmp_path, "kOmegaSST")
    assert "RASModel kOmegaSST;" in (flow / "constant" / "turbulenceProperties").read_text()
    assert (flow / "0" / "omega").exists() and not (flow / "0" / "epsilon").exists()
    rke = case.CaseSettings(mesh="medium", turbulence="realizableKE")
    a = records.case_identity(sst, solver_name("v1912", sst.turbulence))
    b = records.case_identity(rke, solver_name("v1912", rke.turbulence))
    assert a["solver"] == "OpenFOAM v1912 simpleFoam kOmegaSST"  # as every case solved before the option
    assert records.mismatch(a, b) is not None  # a realizableKE case never reuses or restarts from an SST one
    with pytest.raises(ValueError, match="--turbulence"):
        case.CaseSettings(turbulence="kEpsilon")
