"""The fake OpenFOAM fixture and command helpers shared by the RANS build tests."""

import os
from pathlib import Path

import pytest

FAKE = Path(__file__).parent / "fake_openfoam" / "foam.py"
TOOLS = ("blockMesh", "snappyHexMesh", "checkMesh", "simpleFoam", "postProcess", "decomposePar", "reconstructPar")
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def foam(tmp_path, monkeypatch):
    """The fake OpenFOAM first on PATH; returns a helper with its run log and solver PIDs."""
    bin_ = tmp_path / "fakebin"
    bin_.mkdir()
    for t in TOOLS:
        (bin_ / t).symlink_to(FAKE)
    etc = tmp_path / "fakefoam" / "etc"
    etc.mkdir(parents=True)
    (etc / "controlDict").write_text("")
    monkeypatch.setenv("PATH", f"{bin_}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("WM_PROJECT_DIR", str(tmp_path / "fakefoam"))
    monkeypatch.setenv("FAKE_FOAM_LOG", str(tmp_path / "foam.log"))
    monkeypatch.setenv("FAKE_FOAM_PIDS", str(tmp_path / "pids"))

    class Foam:
        log = tmp_path / "foam.log"
        pids = tmp_path / "pids"

        def runs(self, tool="simpleFoam"):
            if not self.log.exists():
                return []
            return [line.split()[1] for line in self.log.read_text().splitlines() if line.split()[0] == tool]

    return Foam()


def _cli(tmp_path, *extra, speeds="2,3", angles="0", res=32, sample="32", out="r.h5"):
    return [
        "rans",
        "--speeds",
        speeds,
        "--angles",
        angles,
        "--cases",
        str(tmp_path / "cases"),
        "--resolution",
        str(res),
        "--sample",
        sample,
        "--out",
        str(tmp_path / out),
        "--workers",
        "1",
        "--mesh",
        "coarse",
        "--propeller",
        "none",
        *extra,
    ]


def _main(args, capsys):
    """Exit code, stdout, and stderr without the progress bar's lines."""
    from surrogates.data.__main__ import main

    code = main(args)
    cap = capsys.readouterr()
    err = "\n".join(line for line in cap.err.replace("\r", "\n").splitlines() if "cond/s" not in line and line.strip())
    return code, cap.out, err


ROOT = "cases/coarse"
