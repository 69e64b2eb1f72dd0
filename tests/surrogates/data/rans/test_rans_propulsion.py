"""The actuator disk (sector zones, exact thrust and torque), the force criterion of a propelled
solve, the wall's y+ statistics and the SUBOFF offsets: no OpenFOAM needed."""

import math

import numpy as np
import pytest

from surrogates.data.rans import propulsion, solver, suboff, wall


def _ring(n=40, seed=0):
    """Cell centres and volumes of a jittered 0.05 m lattice around the disk behind the transom."""
    rng = np.random.default_rng(seed)
    g = np.arange(-0.7, 0.7, 0.05)
    x = np.arange(10.9, 13.3, 0.05)  # the disk 0.6 m (the tests) to 2.0 m (the default) behind the transom
    c = np.stack(np.meshgrid(x, g, g, indexing="ij"), -1).reshape(-1, 3) + rng.normal(
        0, 0.003, (len(x) * len(g) ** 2, 3)
    )
    return c, np.full(len(c), 0.05**3) * rng.uniform(0.9, 1.1, len(c))


def test_the_disk_puts_exactly_the_thrust_and_torque_into_the_water():
    c, v = _ring()
    prop = propulsion.Propeller(thrust_c2=500.0, thrust_c1=10.0, gap_m=0.6, thickness_m=0.3)
    src = propulsion.disk_sources(c, v, prop, stern_x=11.0, speed=2.0)
    assert src.thrust_n == pytest.approx(500 * 4 + 20)
    assert src.forces[:, 0].sum() == pytest.approx(src.thrust_n)
    # torque about the hull axis, each zone's force acting on its cells (uniform per zone volume)
    torque = 0.0
    for z, f in zip(src.zones, src.forces):
        share = v[z] / v[z].sum()
        r = c[z][:, 1:]
        torque += float((share * (r[:, 0] * f[2] - r[:, 1] * f[1])).sum())
    # right-handed: the race turns clockwise seen from astern, a torque along -x
    assert torque == pytest.approx(-prop.torque_nm(2.0), rel=1e-9)
    assert prop.torque_nm(2.0) == pytest.approx(src.thrust_n * 1.25 * 0.85 / (2 * math.pi * 0.7))
    # the zones partition the ring: every disk cell in exactly one sector, radii within hub..tip
    cells = np.concatenate(src.zones)
    assert len(cells) == len(set(cells.tolist())) == src.cells
    r = np.hypot(c[cells, 1], c[cells, 2])
    assert r.min() >= 0.125 and r.max() <= 0.625
    x = c[cells, 0]
    assert x.min() >= 11.45 and x.max() <= 11.75


def test_no_swirl_means_no_torque_and_a_disk_of_few_cells_is_refused():
    c, v = _ring()
    src = propulsion.disk_sources(c, v, propulsion.Propeller(thrust_c2=100.0, swirl=False), 11.0, 3.0)
    assert np.abs(src.forces[:, 1:]).max() == 0.0 and src.torque_nm == 0.0
    with pytest.raises(ValueError, match="cells in the disk .* refine the mesh"):
        propulsion.disk_sources(c[::400], v[::400], propulsion.Propeller(thrust_c2=100.0), 11.0, 3.0)


def test_zones_and_fv_options_are_written_for_openfoam(tmp_path):
    c, v = _ring()
    src = propulsion.disk_sources(c, v, propulsion.Propeller(thrust_c2=100.0, sectors=4), 11.0, 1.0)
    text = propulsion.write_cell_zones(tmp_path, src.zones).read_text()
    assert text.count("type cellZone;") == 4 and "disk3" in text
    body = propulsion.fv_options_text(src, rho=1025.0)
    assert body.count("vectorSemiImplicitSource") == 4 and "volumeMode absolute" in body
    total = sum(float(line.split("((")[1].split()[0]) for line in body.splitlines() if "injectionRateSuSp" in line)
    assert total == pytest.approx(100.0 / 1025.0)  # kinematic: N / rho


def test_the_calibrated_propeller_is_refused_clearly_when_missing_or_broken(tmp_path):
    with pytest.raises(FileNotFoundError, match="no propeller calibration; run python -m studies.propulsion"):
        propulsion.calibrated_propeller(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"propeller": {"thrust_c2": -1}}')
    with pytest.raises(ValueError, match="thrust_c2' is -1"):
        propulsion.calibrated_propeller(bad)


def _coefficients(tmp_path, cd_values, residual=5e-4):
    info = tmp_path / "postProcessing" / "solverInfo" / "0"
    info.mkdir(parents=True)
    rows = "\n".join(
        f"{i + 1} s {residual} 0 1 {residual} 0 1 {residual} 0 1 false G 1e-6 0 1 true s 1e-6 0 1 true s 1e-6 0 1 true"
        for i in range(len(cd_values))
    )
    (info / "solverInfo.dat").write_text(
        "# Time U_solver Ux_initial Ux_final Ux_iters Uy_initial Uy_final Uy_iters Uz_initial Uz_final Uz_iters "
        "U_converged p_solver p_initial p_final p_iters p_converged k_solver k_initial k_final k_iters k_converged "
        "omega_solver omega_initial omega_final omega_iters omega_converged\n" + rows + "\n"
    )
    fc = tmp_path / "postProcessing" / "forceCoeffs" / "0"
    fc.mkdir(parents=True)
    (fc / "coefficient.dat").write_text(
        "# Time Cm Cd Cl Cl(f) Cl(r)\n" + "\n".join(f"{i + 1} 0 {cd} 0 0 0" for i, cd in enumerate(cd_values)) + "\n"
    )


def test_a_propelled_solve_converges_on_its_forces_when_the_residuals_plateau(tmp_path):
    cd = list(np.linspace(0.30, 0.20, 200)) + [0.2 * (1 + 0.001 * math.sin(i)) for i in range(100)]
    _coefficients(tmp_path, cd)
    rep = solver.solve_report(tmp_path, 1e-4, force_window=100, force_tolerance=0.005)
    assert rep.how == "forces" and rep.converged and rep.force_variation < 0.005
    assert solver.forces_settled(tmp_path, 100, 0.005)
    assert not solver.forces_settled(tmp_path, 150, 0.005)  # the window reaches back into the transient


def test_forces_do_not_converge_a_run_whose_residuals_are_high(tmp_path):
    _coefficients(tmp_path, [0.2] * 150, residual=5e-3)
    rep = solver.solve_report(tmp_path, 1e-4, force_window=100, force_tolerance=0.005)
    assert not rep.converged and not solver.forces_settled(tmp_path, 100, 0.005)


def test_the_stop_request_rewrites_stop_at_for_the_running_solver(tmp_path):
    (tmp_path / "system").mkdir()
    ctrl = tmp_path / "system" / "controlDict"
    ctrl.write_text("application simpleFoam;\nstopAt          endTime;\nendTime 1000;\n")
    assert solver.request_stop(tmp_path)
    assert "stopAt          writeNow;" in ctrl.read_text() and "endTime 1000;" in ctrl.read_text()


def test_yplus_is_area_weighted_and_the_band_share_is_by_area():
    areas = np.array([1.0, 1.0, 2.0, 6.0])
    yplus = np.array([10.0, 50.0, 100.0, 400.0])
    assert np.average(yplus, weights=areas) == pytest.approx((10 + 50 + 200 + 2400) / 10)
    assert wall.weighted_quantile(yplus, areas, 0.5) == 400.0
    inside = (yplus >= 30) & (yplus <= 300)
    assert areas[inside].sum() / areas.sum() == pytest.approx(0.3)


def test_suboff_offsets_give_the_published_area_and_volume():
    assert suboff.LENGTH_M == pytest.approx(4.356, abs=1e-3) and suboff.DIAMETER_M == pytest.approx(0.508, abs=1e-3)
    assert suboff.wetted_area_m2() == pytest.approx(5.988, abs=0.005)  # quoted 5.98-5.99 m^2
    assert suboff.volume_m3() == pytest.approx(0.699, abs=0.002)
    r = suboff.radius_ft(np.array([0.0, 3.333, 7.0, 10.645, 13.979, 14.2917]))
    np.testing.assert_allclose(r, [0.0, 0.8333, 0.8333, 0.8333, 0.1175 * 0.8333, 0.0], atol=2e-4)
    from surrogates.data.rans.hull_stl import enclosed_volume

    assert enclosed_volume(suboff.suboff_triangles(120, 48)) == pytest.approx(suboff.volume_m3(), rel=5e-3)


def test_the_source_names_the_disk_its_swirl_and_the_layers():
    from surrogates.data.rans.conditions import source_tag

    assert source_tag("v1912-patch1") == "openfoam-v1912-simpleFoam-kOmegaSST"
    prop = propulsion.Propeller(thrust_c2=1.0)
    assert source_tag("v1912", prop, True) == "openfoam-v1912-simpleFoam-kOmegaSST-disk-swirl-layers"
    # the open bay and the paper's turbulence model are other truths: other sources
    assert source_tag("v1912", prop, True, bay_open=True) == "openfoam-v1912-simpleFoam-kOmegaSST-disk-swirl-layers-bay"
    assert source_tag("v1912", prop, True, "realizableKE").startswith("openfoam-v1912-simpleFoam-realizableKE-disk")
    assert (
        source_tag("v1912", propulsion.Propeller(thrust_c2=1.0, swirl=False), False)
        == "openfoam-v1912-simpleFoam-kOmegaSST-disk"
    )


def test_the_thrust_curve_is_fitted_in_the_relative_error():
    from studies.propulsion import fit_thrust

    exact = [{"speed": u, "thrust_n": 400 * u**2 + 120 * u - 30} for u in (0.5, 1, 2, 3, 5)]
    assert fit_thrust(exact) == pytest.approx((400, 120, -30), rel=1e-9)
    # the shipped calibration's points: every speed within 1 % (an unweighted c2, c1 fit was 15 % out at 0.5 m/s)
    import json

    cal = json.loads((propulsion.CALIBRATION).read_text())
    prop = propulsion.calibrated_propeller()
    for p in cal["points"]:
        assert prop.thrust_n(p["speed"]) == pytest.approx(p["thrust_n"], rel=0.01)
        assert abs(p["thrust_over_drag"] - 1) <= 0.02 and 0.05 <= p["thrust_deduction"] <= 0.35
    assert fit_thrust(exact[:2])[2] == 0.0  # two points: no constant
