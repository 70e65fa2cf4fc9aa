import math

import numpy as np
import pytest

from ev_srm_env import magnetics as M
from ev_srm_env.kernels.magnetics import bilinear, grid_cell
from ev_srm_env.params import PRESETS, MotorParams, get_preset


def _exact_current(theta, psi, motor):
    """Newton solve of the analytic ψ(θ, i) = psi, vectorised (independent of the tables)."""
    k1 = motor.psi_m - motor.l_sat * motor.i_m
    k2 = (motor.l_d - motor.l_sat) / k1
    f, _ = M.shape_function(theta, motor.period, motor.pole_arcs)
    i = np.zeros_like(psi)
    for _ in range(80):
        g = M.flux_linkage(theta, i, motor) - psi
        i -= g / (motor.l_q + f * ((motor.l_sat - motor.l_q) + k1 * k2 * np.exp(-k2 * i)))
    return i


def lookup(table, x_row, x_col):
    """The plant's bilinear look-up (its grid_cell and bilinear) at grid coordinates, uncached."""
    j, j_f = grid_cell(x_row, np.uint64(0), 0.0, table.shape[0] - 2)
    k, k_f = grid_cell(x_col, np.uint64(0), 0.0, table.shape[1] - 2)
    return bilinear(table, j, x_row - j_f, k, x_col - k_f)


def _table_at(table, tables, theta, y, inv_dy):
    g = tables.grid()
    out = np.empty(theta.size)
    for n, (th, yy) in enumerate(zip(theta, y, strict=True)):
        out[n] = lookup(table, float(th) * g[0], float(yy) * inv_dy)
    return out


def test_peak_static_torque_matches_the_1hp_machine(params, tables):
    # the default preset's calibration: ≈ 3.3 N·m at 6 A (params.py says where it comes from)
    theta = np.linspace(0, params.motor.theta_aligned, 721)
    peak = M.static_torque(theta, 6.0, params.motor).max()
    assert peak == pytest.approx(3.3, rel=0.01)
    assert np.abs(tables.torque).max() >= peak  # the table reaches beyond the limit


def test_flux_and_current_increase_monotonically(tables):
    assert np.all(np.diff(tables.flux, axis=1) > 0)
    assert np.all(np.diff(tables.current, axis=1) > 0)


def test_tables_are_symmetric_about_aligned(tables):
    # rows j and n − j are mirror angles about aligned (n/2)
    assert np.allclose(tables.flux, tables.flux[::-1], atol=1e-12)
    assert np.allclose(tables.current, tables.current[::-1], atol=1e-9)
    assert np.allclose(tables.torque, -tables.torque[::-1], atol=1e-9)


def _coenergy_error(tables):
    """Largest |∂W'/∂θ − T| over the table, as a share of the largest torque: W'(θ, i) = ∫ψ di
    by the trapezoid rule on the flux table, then ∂/∂θ by central differences."""
    i = tables.i_grid
    w = np.concatenate([np.zeros((tables.flux.shape[0], 1)),
                        np.cumsum(0.5 * (tables.flux[:, 1:] + tables.flux[:, :-1]) * np.diff(i),
                                  axis=1)], axis=1)
    d_theta = tables.period / tables.n_theta
    dw = (w[2:] - w[:-2]) / (2 * d_theta)
    return np.max(np.abs(dw - tables.torque[1:-1])) / np.abs(tables.torque).max()


def test_torque_is_the_coenergy_derivative_of_the_flux_table(tables):
    assert _coenergy_error(tables) < 0.005


def test_pole_arcs_set_the_flat_zones_and_the_tables_stay_coenergy_consistent(params):
    """β_s = 21°, β_r = 23° on the 8/6 machine: overlap from 30 − 22 = 8° to 30 − 1 = 29° of
    the 60° pitch. Over the unaligned zone the flux is L_q·i and the torque zero, over the
    aligned one (29–31°) the flux is the aligned curve, in between it rises monotonically; the
    tables stay co-energy consistent. Half-period arcs (the default) are 3x² − 2x³."""
    deg = math.pi / 180
    motor = params.motor._replace(beta_s=21 * deg, beta_r=23 * deg).check()
    theta = np.linspace(0.0, motor.period, 1201)
    f, df = M.shape_function(theta, motor.period, motor.pole_arcs)
    a = np.degrees(theta)
    unaligned, aligned = (a <= 8.0) | (a >= 52.0), (a >= 29.0) & (a <= 31.0)
    assert np.all(f[unaligned] == 0.0) and np.all(df[unaligned] == 0.0)
    assert np.all(f[aligned] == 1.0) and np.all(df[aligned] == 0.0)
    rising = (a > 8.01) & (a < 28.99)
    assert np.all(np.diff(f[rising]) > 0) and np.all(df[rising] > 0)
    x = np.where(theta <= motor.theta_aligned, theta, motor.period - theta) / motor.theta_aligned
    f0, _ = M.shape_function(theta, motor.period, params.motor.pole_arcs)
    assert np.allclose(f0, 3 * x ** 2 - 2 * x ** 3, rtol=0, atol=1e-15)
    # unset arcs are half of any machine's pitch: a 6/4 motor built by hand has no flat zone
    six_four = MotorParams(phases=3.0, stator_poles=6.0, rotor_poles=4.0).check()
    assert six_four.pole_arcs == (0.5 * six_four.period, 0.5 * six_four.period)
    assert M.shape_function(np.radians(11.25), six_four.period, six_four.pole_arcs)[0] > 0.1
    tables = M.tables_from_motor(params._replace(motor=motor))
    # co-energy consistency in integral form, W'(θ) − W'(0) = ∫T dθ (the derivative form's
    # central difference straddles the ramp's corners, where f'' jumps)
    i = tables.i_grid
    w = np.concatenate([np.zeros((tables.flux.shape[0], 1)),
                        np.cumsum(0.5 * (tables.flux[:, 1:] + tables.flux[:, :-1]) * np.diff(i),
                                  axis=1)], axis=1)
    d_theta = tables.period / tables.n_theta
    work = np.concatenate([np.zeros((1, i.size)), np.cumsum(
        0.5 * (tables.torque[1:] + tables.torque[:-1]) * d_theta, axis=0)])
    swing = w.max(axis=0) - w.min(axis=0)
    amps = i >= 1.0  # the trapezoid in i is coarse for the first few columns
    assert np.max(np.abs(work - (w - w[0]))[:, amps] / swing[amps]) < 0.002
    rows = np.degrees(tables.theta) <= 8.0
    assert np.abs(tables.torque[rows]).max() < 1e-9 * np.abs(tables.torque).max()
    assert np.allclose(tables.flux[rows], motor.l_q * tables.i_grid, rtol=1e-12, atol=0)
    peak = M.static_torque(theta, 6.0, motor).max()
    assert peak == pytest.approx(M.static_torque(theta, 6.0, params.motor).max() * 30 / 21,
                                 rel=1e-6)  # the same co-energy swing over a 21° ramp


@pytest.mark.parametrize(("arcs", "match"), [((0.0, 0.4), "beta_s"), ((0.4, -0.1), "beta_r"),
                                             ((0.6, 0.5), "beta_s \\+ beta_r")])
def test_pole_arcs_that_do_not_fit_the_pitch_are_refused(params, arcs, match):
    with pytest.raises(ValueError, match=match):
        params.motor._replace(beta_s=arcs[0], beta_r=arcs[1]).check()


def test_torque_is_not_half_i_squared_dl_dtheta_once_saturated(params):
    # saturated, W' = ∫ψ di exceeds ½·ψ·i, so ½·i²·dL/dθ with L = ψ/i understates the torque
    # (1.7 against 3.3 N·m at 6 A): the co-energy form is required
    m = params.motor
    theta, h, i = m.theta_aligned / 2, 1e-6, 6.0
    dl = (M.flux_linkage(theta + h, i, m) - M.flux_linkage(theta - h, i, m)) / (2 * h) / i
    assert 0.5 * i ** 2 * dl < 0.6 * M.static_torque(theta, i, m)


def test_table_interpolation_error_is_below_half_a_percent(params, tables):
    rng = np.random.default_rng(1)
    theta = rng.uniform(0, tables.period, 4000)
    psi = rng.uniform(0, tables.psi_max, 4000)
    i_exact = _exact_current(theta, psi, params.motor)
    i_tab = _table_at(tables.current, tables, theta, psi, tables.grid()[1])
    assert np.max(np.abs(i_tab - i_exact)) < 0.005 * params.converter.i_max
    i = rng.uniform(0, tables.i_top, 4000)
    t_exact = M.static_torque(theta, i, params.motor)
    t_tab = _table_at(tables.torque, tables, theta, i, tables.grid()[2])
    assert np.max(np.abs(t_tab - t_exact)) < 0.005 * M.static_torque(tables.period / 4, 6.0,
                                                                        params.motor)


def test_field_energy_is_the_integral_of_i_dpsi(params, tables):
    theta, psi = 0.3, 0.2
    grid = np.linspace(0, psi, 4001)
    i = _exact_current(np.full_like(grid, theta), grid, params.motor)
    expected = float(np.sum(0.5 * (i[1:] + i[:-1]) * np.diff(grid)))
    assert M.field_energy(tables, theta, psi) == pytest.approx(expected, rel=2e-3)


def _samples(params, n_theta=61, i_max=12.0, half=False, with_torque=True):
    m = params.motor
    theta = np.linspace(0, m.theta_aligned if half else m.period, n_theta)
    current = np.linspace(0, i_max, 121)
    th, ii = np.meshgrid(theta, current, indexing="ij")
    torque = M.static_torque(th, ii, m) if with_torque else None
    return theta, current, M.flux_linkage(th, ii, m), torque


@pytest.mark.parametrize("ext", ["npz", "csv"])
@pytest.mark.parametrize("half", [False, True])
def test_user_file_round_trip_matches_the_analytic_tables(params, tables, tmp_path, ext, half):
    path = tmp_path / f"machine.{ext}"
    M.save_flux_samples(path, *_samples(params, half=half))
    loaded = M.tables_from_file(path, params)
    assert loaded.psi_max == pytest.approx(tables.psi_max, rel=1e-3)
    assert np.max(np.abs(loaded.current - tables.current)) < 0.01 * params.converter.i_max
    assert np.max(np.abs(loaded.torque - tables.torque)) < 0.01 * np.abs(tables.torque).max()


def test_missing_torque_is_derived_by_coenergy(params, tables, tmp_path):
    path = tmp_path / "flux_only.npz"
    M.save_flux_samples(path, *_samples(params, n_theta=241, with_torque=False))
    loaded = M.tables_from_file(path, params)
    assert np.max(np.abs(loaded.torque - tables.torque)) < 0.01 * np.abs(tables.torque).max()


def test_malformed_samples_are_rejected(params):
    theta, current, psi, torque = _samples(params)
    period = params.motor.period

    def build(**kw):
        args = dict(theta=theta, current=current, psi=psi, torque=torque)
        args.update(kw)
        return M.build_tables(args["theta"], args["current"], args["psi"], args["torque"],
                              period=period, psi_max=0.3)

    bad = psi.copy()
    bad[10, 50] = bad[10, 49]
    with pytest.raises(ValueError, match="increase strictly"):
        build(psi=bad)
    with pytest.raises(ValueError, match="shape"):
        build(psi=psi[:, :-1])
    nan = psi.copy()
    nan[3, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        build(psi=nan)
    with pytest.raises(ValueError, match="cover one period"):
        build(theta=theta * 0.9)
    with pytest.raises(ValueError, match="start at 0"):
        build(current=current + 0.1)
    with pytest.raises(ValueError, match="torque must have the shape"):
        build(torque=torque[:-1])


def test_bad_files_are_rejected_with_the_reason(params, tmp_path):
    np.savez(tmp_path / "no_psi.npz", theta_deg=np.arange(3.0), current=np.arange(3.0))
    with pytest.raises(ValueError, match="missing arrays"):
        M.load_flux_samples(tmp_path / "no_psi.npz")
    (tmp_path / "bad.csv").write_text("angle,i,flux\n0,0,0\n")
    with pytest.raises(ValueError, match="header"):
        M.load_flux_samples(tmp_path / "bad.csv")
    (tmp_path / "holes.csv").write_text("theta_deg,current,psi\n0,0,0\n0,1,0.1\n30,0,0\n")
    with pytest.raises(ValueError, match="full grid"):
        M.load_flux_samples(tmp_path / "holes.csv")
    with pytest.raises(ValueError, match="npz or .csv"):
        M.load_flux_samples(tmp_path / "table.txt")
    M.save_flux_samples(tmp_path / "low.npz", *_samples(params, i_max=4.0))
    with pytest.raises(ValueError, match="at least"):
        M.tables_from_file(tmp_path / "low.npz", params)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_builds_consistent_tables(name):
    p = get_preset(name)
    t = M.tables_from_motor(p)
    assert t.period == pytest.approx(2 * math.pi / p.motor.rotor_poles)
    assert np.allclose(t.torque, -t.torque[::-1], atol=1e-9)
    # the largest current at the top flux is the unaligned one, ψ_max/L_q (ψ = L_q·i there)
    assert t.current[0, -1] == pytest.approx(t.psi_max / p.motor.l_q, rel=1e-6)
