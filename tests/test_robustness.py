"""Robustness: every symbolic result asserted, every margin backed by a small simulation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp

from linetrack_analysis import geometry
from linetrack_analysis import robustness as R
from linetrack_analysis.cli import main
from linetrack_analysis.scenario import paper_scenario, scenario_from_dict
from linetrack_analysis.symbols import K1, K2, K3, c1, c3, f, h, s, theta, y

SC = paper_scenario()
CFG = R.RobustnessConfig()


def test_calibration_vdot_is_indefinite_unless_kappa_is_one():
    sym = R.calibration_symbolic()
    k = R.kappa
    expected = (1 - k) * f * s / h * K3 * c1 * c3 - K2 * c1**2
    assert sp.simplify(sym["dV_dt"] - expected) == 0
    assert sp.simplify(sym["dV_dt"].subs(k, 1) + K2 * c1**2) == 0
    # indefinite: positive somewhere for kappa = 2
    val = sym["dV_dt"].subs({k: 2, K2: 1, K3: 1, f: 1, h: 1, s: 1, c1: 0.01, c3: -1})
    assert val > 0


def test_calibration_linearisation_is_stable_for_every_positive_kappa():
    sym = R.calibration_symbolic()
    pos = {v: sp.Symbol(v.name, positive=True) for v in (K1, K2, K3, f, h, s)}
    assert sym["trace"].xreplace(pos).is_negative
    assert sym["det"].xreplace(pos).is_positive
    assert sym["equilibria"] == [0]
    assert sp.simplify(sym["zeta"] * sp.sqrt(R.kappa) - sym["zeta"].subs(R.kappa, 1)) == 0


def test_calibration_simulation_converges_near_one_and_overshoots_for_large_kappa():
    cfg = R.config_from_dict({"kappa": [0.5, 20.0, 3]})
    res = R.calibration_analysis(SC, cfg)
    rows = {round(r["kappa"], 6): r for r in res["rows"]}
    assert all(r["converged"] for r in rows.values())
    assert rows[20.0]["overshoot_y"] > rows[0.5]["overshoot_y"]
    assert all(r["max_re_pole"] < 0 for r in rows.values())


def test_mounted_line_reduces_to_the_paper_without_errors():
    k1, k3 = geometry.mounted_line(0, 0, 0)
    n1, n3 = geometry.normalised_line()
    for th in (-1.0, 0.2, 1.3):
        point = {theta: th, y: 0.4, f: 1.5, h: 0.8}
        assert abs(float((k1 - n1).subs(point))) < 1e-12
        assert abs(float((k3 - n3).subs(point))) < 1e-12


def test_mounted_line_does_not_depend_on_x():
    d, psi, tau = 0.2, 0.1, 0.05
    p = [geometry.project_floor_point_mounted(sp.Float(lam), 0, d, psi, tau) for lam in (3.0, 5.0)]
    k = geometry.line_through_points(*p)
    k1, k3 = geometry.mounted_line(d, psi, tau)
    point = {sp.Symbol("x", real=True): 2.0, theta: 0.3, y: -0.2, f: 1.0, h: 1.0}
    assert abs(float((k[0] - k1).subs(point))) < 1e-9
    assert abs(float((k[1] - k3).subs(point))) < 1e-9


def test_yaw_bias_closed_form_and_equilibrium_agree():
    sym = R.mounting_symbolic()
    assert (
        sp.simplify(
            sym["y_star"] + K2 * h**2 * sp.sin(sp.Symbol("psi", real=True)) / (K3 * f**2 * s)
        )
        == 0
    )
    psi = math.radians(4)
    eq = R.mounting_equilibrium(SC, 0.0, psi, 0.0)
    assert eq["stable"]
    assert math.isclose(eq["y_star"], R.yaw_bias(SC, psi), rel_tol=1e-9)


def test_yaw_bias_is_where_the_sampled_loop_settles():
    psi = math.radians(5)
    d, tau = 0.0, 0.0

    def measure(q):
        k1, k3 = R._mounted_functions()[0](
            q[1], q[2], d, psi, tau, SC.K1, SC.K2, SC.K3, SC.f, SC.h, SC.s
        )
        return float(k1), float(k3)

    run = R.simulate_sampled(
        scenario_from_dict({"simulation": {"horizon": 30.0}}), 100.0, measure=measure
    )
    assert run["status"] == "ok"
    assert math.isclose(run["q"][-1, 1], R.yaw_bias(SC, psi), rel_tol=1e-3)


def test_offset_and_tilt_leave_no_bias():
    for args in ((0.3, 0.0, 0.0), (-0.3, 0.0, 0.0), (0.0, 0.0, math.radians(8))):
        eq = R.mounting_equilibrium(SC, *args)
        assert abs(eq["y_star"]) < 1e-9 and eq["stable"]


def test_measurement_error_propagation_matches_monte_carlo():
    res = R.measurement_analysis(SC, CFG)
    pred, mc = np.array(res["predicted_std_c1_c3"]), np.array(res["monte_carlo_std_c1_c3"])
    np.testing.assert_allclose(mc, pred, rtol=0.08)
    assert res["line_in_view"] and res["steady_std_y_m"] > 0


def test_small_field_of_view_loses_the_line():
    run = R.simulate_sampled(SC, 30.0, pixel_size=0.002, resolution=(320, 240))
    assert run["status"] == "lost_line"


def test_unicycle_step_is_exact():
    q = np.array([0.0, 0.0, 0.3])
    one = R.unicycle_step(q, 0.5, 0.7, 1.0)
    many = q
    for _ in range(1000):
        many = R.unicycle_step(many, 0.5, 0.7, 1e-3)
    np.testing.assert_allclose(one, many, atol=1e-12)


def test_delay_margin_linear_and_nonlinear():
    sc = scenario_from_dict({"gains": {"K2": 1.0}})
    res = R.sampling_analysis(sc, CFG)
    dmax = res["max_stable_delay_frames"]
    assert dmax >= 1
    assert R._stable(sc, 1 / 30, dmax) and not R._stable(sc, 1 / 30, dmax + 1)
    assert res["nonlinear_at_max_delay"]["converged"]
    # far beyond the margin the nonlinear loop does not settle either
    far = R._sampled_metrics(R.simulate_sampled(sc, 30.0, 4 * (dmax + 1)), sc)
    assert not far["converged"]


def test_lowest_frame_rate_brackets_stability():
    fr = R.sampling_analysis(SC, CFG)["min_stable_frame_rate"]
    assert R._stable(SC, 1 / (fr * 1.01), 0) and not R._stable(SC, 1 / (fr / 1.01), 0)


def test_saturation_margin():
    cfg = R.config_from_dict({"omega_max": [0.05, 1.0, 4]})
    res = R.saturation_analysis(SC, cfg)
    conv = [r["converged"] for r in res["rows"]]
    assert conv[-1] and not conv[0]


def test_image_loop_tracks_the_ideal_loop():
    res = R.image_loop(SC, CFG, frames=15)
    assert res["status"] == "ok" and res["frames"] == 16
    assert res["max_abs_diff_c"] < 0.05


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"resolution": [-640, 480]}, "resolution"),
        ({"resolution": [0, 480]}, "resolution"),
        ({"delay_frames": -1}, "delay_frames"),
        ({"kappa": [0.0, 10.0, 5]}, "kappa"),
        ({"kappa": [-1.0, 10.0, 5]}, "kappa"),
        ({"pixel_size": 0}, "pixel_size"),
        ({"noise_px": -0.1}, "noise_px"),
        ({"frame_rate": 0}, "frame_rate"),
        ({"omega_max": [0, 1, 3]}, "omega_max"),
        ({"kapa": [1, 2, 3]}, "kapa"),
    ],
)
def test_bad_settings_exit_2_and_write_nothing(tmp_path, capsys, data, key):
    with pytest.raises(R.RobustnessError) as err:
        R.config_from_dict(data)
    assert str(err.value).startswith(key)
    cfg = tmp_path / "r.toml"
    cfg.write_text("\n".join(f"{k} = {json.dumps(v)}" for k, v in data.items()) + "\n")
    out = tmp_path / "out"
    assert main(["robustness", "--config", str(cfg), "--out", str(out)]) == 2
    assert key in capsys.readouterr().err
    assert not out.exists()


def test_mounted_image_dynamics_reduce_to_eq11_without_errors():
    from linetrack_analysis import kinematics
    from linetrack_analysis.symbols import omega

    dyn = R.mounted_image_dynamics().subs(
        {
            sp.Symbol("d", real=True): 0,
            sp.Symbol("psi", real=True): 0,
            sp.Symbol("tau", real=True): 0,
        }
    )
    ref = kinematics.image_dynamics()
    k1, k3 = geometry.normalised_line()
    for th, yy in ((0.3, -0.4), (-1.1, 0.7)):
        point = {theta: th, y: yy, f: 1.2, h: 0.9, s: 0.5, omega: 0.3}
        ref_at = ref.subs({c1: k1, c3: k3}).subs(point)
        assert max(abs(float(a - b)) for a, b in zip(dyn.subs(point), ref_at, strict=True)) < 1e-12


def test_yaw_error_biases_the_image_equilibrium():
    """With a yaw error, c1 = -tan(psi) at the equilibrium (theta = 0): the image is not driven to 0."""
    psi = 0.1
    k1, _ = R._mounted_functions()[0](
        R.yaw_bias(SC, psi), 0.0, 0.0, psi, 0.0, SC.K1, SC.K2, SC.K3, SC.f, SC.h, SC.s
    )
    assert math.isclose(k1, -math.tan(psi), rel_tol=1e-9)
