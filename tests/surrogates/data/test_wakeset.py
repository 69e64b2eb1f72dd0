import numpy as np
import pytest

from surrogates.data.dataset import load_dataset
from surrogates.data.wakeset import WakesetError, find_cases, import_wakeset

R = 12
EDGE = 2.0  # m per voxel; the export covers a 24 m cube
DASH = (
    "cellnumber,x-coordinate,y-coordinate,z-coordinate,velocity-magnitude,"
    "x-velocity,y-velocity,z-velocity,total-pressure,static-pressure"
)
UNDER = (
    "CellNumber, X_Coordinate, Y_Coordinate, Z_Coordinate, Velocity_Magnitude, "
    "X_Velocity, Y_Velocity, Z_Velocity, Total_Pressure, Static_Pressure"
)


def hull_hole(i, j, k):
    """A 4 x 2 x 2 block of voxels with no cells: the 'hull' absent from the export."""
    return 4 <= i < 8 and 5 <= j < 7 and 5 <= k < 7


def field(speed, i, j, k):
    return speed * (1.0 + 0.01 * i - 0.02 * j + 0.005 * k)


def write_case(path, speed, header, jitter=0.0, rng=None, drop_col=None):
    cols = header.split(",")
    rows = []
    n = 0
    for i in range(R):
        for j in range(R):
            for k in range(R):
                if hull_hole(i, j, k):
                    continue
                x, y, z = (np.array([i, j, k]) + 0.5) * EDGE - 12.0  # centred on the origin
                if rng is not None:
                    x, y, z = np.array([x, y, z]) + rng.uniform(-jitter, jitter, 3)
                v = field(speed, i, j, k)
                rows.append([n, x, y, z, v, v, 0.0, 0.0, 101325.0, 101000.0])
                n += 1
    if drop_col is not None:
        idx = [c.strip().lower().replace("_", "-") for c in cols].index(drop_col)
        cols = cols[:idx] + cols[idx + 1 :]
        rows = [r[:idx] + r[idx + 1 :] for r in rows]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as fh:
        fh.write(",".join(cols) + "\n")
        for r in rows:
            fh.write(",".join(f"{v:.6f}" for v in r) + "\n")


@pytest.fixture
def wakeset_root(tmp_path):
    root = tmp_path / "WAKESET"
    rng = np.random.default_rng(0)
    # a plain file, dash headers
    write_case(root / "Forward_0100_ms_Angle_00_CUBE_128.csv", 1.0, DASH, 0.2, rng)
    # a folder holding the cell export and plane exports; underscore headers
    case = root / "Forward_0250_ms_Angle_15_CUBE_128"
    write_case(case / "cells.csv", 2.5, UNDER, 0.2, rng)
    (case / "Planes" / "Vertical").mkdir(parents=True)
    (case / "Planes" / "Vertical" / "vertical.csv").write_text(DASH + "\n0,0,0,0,1,1,0,0,0,0\n")
    (case / "Planes" / "Horizontal").mkdir(parents=True)
    return root


def test_find_cases(wakeset_root):
    cases = find_cases(wakeset_root)
    assert [(c.speed, c.angle) for c in cases] == [(1.0, 0.0), (2.5, 15.0)]
    assert all("Planes" not in str(c.path) for c in cases)


def test_import_maps_cells_and_marks_hull_solid(wakeset_root, tmp_path):
    out = import_wakeset(
        wakeset_root,
        tmp_path / "ws.h5",
        resolution=R,
        domain_m=R * EDGE,
        origin_m=(-12.0, -12.0, -12.0),
        dtype="float32",
    )
    ds = load_dataset(out)
    assert ds.source == "wakeset-csv" and ds.resolution == R
    assert ds.voxel_m == pytest.approx(EDGE)
    expected_solid = np.array([[[hull_hole(i, j, k) for k in range(R)] for j in range(R)] for i in range(R)])
    assert np.array_equal(ds.solid, expected_solid)
    for n, speed in enumerate((1.0, 2.5)):
        v = ds.velocity[n]
        for i, j, k in [(0, 0, 0), (11, 3, 7), (3, 6, 6), (8, 5, 5)]:
            assert v[i, j, k] == pytest.approx(field(speed, i, j, k), rel=1e-5)
        assert np.all(v[ds.solid] == 0)
    assert not ds.solid[ds.goal_index]
    assert ds.goal_index[2] < 5  # below the hull block


def test_default_domain_from_cells(wakeset_root, tmp_path):
    out = import_wakeset(wakeset_root, tmp_path / "ws.h5", resolution=R)
    ds = load_dataset(out)
    assert ds.domain_m[0] == pytest.approx(24.0, abs=0.6)  # the cells' extent (centres jittered by 0.2 m)
    assert ds.solid.sum() >= 8


def test_speed_scale(wakeset_root, tmp_path):
    out = import_wakeset(wakeset_root, tmp_path / "ws.h5", resolution=R, speed_scale=0.001)
    assert load_dataset(out).speed.tolist() == pytest.approx([0.1, 0.25])


def test_missing_column(tmp_path):
    root = tmp_path / "W"
    write_case(root / "Forward_0100_ms_Angle_00_CUBE_128.csv", 1.0, DASH, drop_col="velocity-magnitude")
    with pytest.raises(
        WakesetError, match=r"Forward_0100_ms_Angle_00_CUBE_128\.csv: column 'velocity-magnitude' missing"
    ):
        import_wakeset(root, tmp_path / "x.h5", resolution=R)
    assert not (tmp_path / "x.h5").exists()


def test_no_cases(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(WakesetError, match="no CSV named like"):
        find_cases(tmp_path / "empty")


def _write_published_layout(path, ds, index, rng, drop_fraction=0.015):
    """One condition as a Fluent cell export in the published layout: padded headers,
    scientific notation, no cells in the hull, ~1.5 % of cells missing away from it."""
    from scipy import ndimage

    solid = ds.solid
    near_hull = ndimage.binary_dilation(solid, iterations=2)
    v = ds.velocity[index].astype(np.float64)
    ii, jj, kk = np.nonzero(~solid)
    keep = np.ones(len(ii), bool)
    far = ~near_hull[ii, jj, kk]
    drop = rng.random(len(ii)) < drop_fraction
    keep &= ~(drop & far)
    xyz = np.asarray(ds.origin_m) + (np.stack([ii, jj, kk], 1) + 0.5) * ds.voxel_m
    header = (
        "    cellnumber,    x-coordinate,    y-coordinate,    "
        "z-coordinate,velocity-magnitude,      x-velocity,      y-velocity,      "
        "z-velocity,  total-pressure, static-pressure"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as fh:
        fh.write(header + "\n")
        for n, (p, (a, b, c)) in enumerate(zip(xyz[keep], np.stack([ii, jj, kk], 1)[keep])):
            s = v[a, b, c]
            fh.write(
                f"{n + 1:14d},{p[0]:16.9E},{p[1]:16.9E},{p[2]:16.9E},{s:16.9E},"
                f"{s:16.9E},{0.0:16.9E},{0.0:16.9E},{101325.0:16.9E},{101000.0:16.9E}\n"
            )
    return int((~keep).sum())


def test_round_trip_through_the_published_csv_layout(tmp_path):
    """Synthetic conditions written as WAKESET exports import back to the same fields, hull and goal."""
    from surrogates.data.build import build_synthetic

    src = tmp_path / "synthetic_32.h5"
    build_synthetic(src, 32, "1.0:2.5:1.5", "0:15:15", dtype="float32")
    ds = load_dataset(src)
    rng = np.random.default_rng(0)
    root = tmp_path / "WAKESET" / "Volumes"
    dropped = 0
    for i in range(ds.n_conditions):
        name = f"Forward_{int(round(ds.speed[i] * 100)):04d}_ms_Angle_{int(ds.angle[i]):02d}_CUBE_128.csv"
        dropped += _write_published_layout(root / name, ds, i, rng)
    assert dropped > 0.01 * ds.n_conditions * (~ds.solid).sum() * 0.5
    out = import_wakeset(tmp_path / "WAKESET", tmp_path / "ws.h5", resolution=32, domain_m=155.0, dtype="float32")
    ws = load_dataset(out)
    assert np.array_equal(ws.solid, ds.solid)  # hull exact; missing cells are gaps, not hull
    assert ws.goal_index == ds.goal_index  # the generator's goal rule
    assert np.allclose(ws.origin_m, ds.origin_m) and ws.voxel_m == pytest.approx(ds.voxel_m)
    order = [
        int(np.flatnonzero(np.isclose(ds.speed, s) & np.isclose(ds.angle, a))[0]) for s, a in zip(ws.speed, ws.angle)
    ]
    for w, i in enumerate(order):
        a, b = ws.velocity[w][~ds.solid], ds.velocity[i][~ds.solid].astype(np.float64)
        exact = np.isclose(a, b, rtol=1e-6, atol=1e-6)
        assert exact.mean() > 0.97  # every cell present comes back to float tolerance
        assert np.abs(a - b).max() < 0.1 * float(ds.speed[i])  # gaps take a neighbour's value


def test_a_cut_export_is_refused_or_skipped_and_listed(wakeset_root, tmp_path, capsys):
    write_case(wakeset_root / "Forward_0300_ms_Angle_30_CUBE_128.csv", 3.0, DASH)
    cut = wakeset_root / "Forward_0300_ms_Angle_30_CUBE_128.csv"
    lines = cut.read_text().splitlines(keepends=True)
    cut.write_text("".join(lines[: len(lines) // 2]))  # an interrupted download, cut at a line
    with pytest.raises(WakesetError, match=r"Angle_30_CUBE_128\.csv: \d+ rows against a median .* a cut export"):
        import_wakeset(wakeset_root, tmp_path / "x.h5", resolution=R)
    assert not (tmp_path / "x.h5").exists()
    ds = load_dataset(import_wakeset(wakeset_root, tmp_path / "y.h5", resolution=R, skip_bad=True))
    assert ds.n_conditions == 2 and ds.solid.sum() <= 16 + 8  # the hull, not half the domain
    assert "left out" in capsys.readouterr().out


def test_duplicated_cells_are_refused(tmp_path):
    root = tmp_path / "W"
    write_case(root / "Forward_0100_ms_Angle_00_CUBE_128.csv", 1.0, DASH)
    f = root / "Forward_0100_ms_Angle_00_CUBE_128.csv"
    body = f.read_text().splitlines()
    f.write_text("\n".join(body + body[1:]) + "\n")
    with pytest.raises(WakesetError, match="cells share their coordinates"):
        import_wakeset(root, tmp_path / "x.h5", resolution=R)


def test_every_name_is_parsed_or_refused(tmp_path, capsys):
    root = tmp_path / "W"
    write_case(root / "Forward_0300_ms_Angle_05.5_CUBE_128.csv", 3.0, DASH)
    write_case(root / "Forward_0300_ms_Angle_10_CUBE_128.csv", 3.0, DASH)
    assert [c.angle for c in find_cases(root)] == [5.5, 10.0]  # not 5
    write_case(root / "forward_0300_ms.csv", 3.0, DASH)
    write_case(root / "Forward_0000_ms_Angle_00_CUBE_128.csv", 3.0, DASH)
    with pytest.raises(WakesetError, match=r"2 CSV\(s\) not named as a condition"):
        find_cases(root)
    assert len(find_cases(root, skip_bad=True)) == 2
    assert "forward_0300_ms.csv" in capsys.readouterr().out


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"resolution": 0}, "--resolution"),
        ({"resolution": 100000}, "--resolution"),
        ({"speed_scale": -0.01}, "--speed-scale"),
        ({"speed_scale": float("nan")}, "--speed-scale"),
        ({"origin_m": (float("nan"), 0, 0)}, "--origin"),
        ({"domain_m": -5.0}, "--domain"),
    ],
)
def test_bad_import_options_are_named(wakeset_root, tmp_path, kw, match):
    with pytest.raises(WakesetError, match=match):
        import_wakeset(wakeset_root, tmp_path / "x.h5", **kw)
    assert not (tmp_path / "x.h5").exists()


def test_a_negative_origin_is_a_value_on_the_command_line(wakeset_root, tmp_path):
    from surrogates.data.__main__ import main

    rc = main(
        [
            "import-wakeset",
            str(wakeset_root),
            "--out",
            str(tmp_path / "ws.h5"),
            "--resolution",
            str(R),
            "--domain",
            "24",
            "--origin",
            "-12,-12,-12",
        ]
    )
    assert rc == 0 and load_dataset(tmp_path / "ws.h5").origin_m == (-12.0, -12.0, -12.0)
