"""The paper's turbulence model on a case written from the kOmegaSST template: realizableKE with
standard wall functions (``epsilonWallFunction``, ``nutkWallFunction``). Done in place, so the
template, whose digest is part of every case's identity, stays as it is."""

from __future__ import annotations

from pathlib import Path


def use_realizable_ke(case: Path, epsilon: float) -> None:
    """Turn a case written from the (kOmegaSST) template into the paper's model: realizableKE with
    standard wall functions (``epsilonWallFunction``, ``nutkWallFunction``), ``epsilon`` (m^2/s^3) the inflow's
    dissipation. Done in place, so the template, whose digest is part of every case's
    identity, stays as it is."""
    case = Path(case)

    def edit(rel: str, pairs: list[tuple[str, str]]) -> None:
        path = case / rel
        text = path.read_text()
        for old, new in pairs:
            if old not in text:
                raise KeyError(f"{path}: expected {old!r} to turn the case into realizableKE")
            text = text.replace(old, new)
        path.write_text(text)

    edit("constant/turbulenceProperties", [("RASModel kOmegaSST;", "RASModel realizableKE;")])
    edit("0/nut", [("nutUSpaldingWallFunction", "nutkWallFunction")])
    edit("system/fvSchemes", [("omega", "epsilon")])
    edit("system/fvSolution", [("(U|k|omega)", "(U|k|epsilon)"), ("omega ", "epsilon ")])
    eps = float(epsilon)
    (case / "0" / "epsilon").write_text(
        "FoamFile { version 2.0; format ascii; class volScalarField; object epsilon; }\n"
        "dimensions      [0 2 -3 0 0 0 0];\n"
        f"internalField   uniform {eps:.6g};\n"
        "boundaryField\n{\n"
        f"    farfield {{ type inletOutlet; inletValue uniform {eps:.6g}; value uniform {eps:.6g}; }}\n"
        f"    hull     {{ type epsilonWallFunction; value uniform {eps:.6g}; }}\n"
        "}\n"
    )
    (case / "0" / "omega").unlink()
