"""simulate(), Result and the solver's stopping reasons (MODEL.md 10, 11)."""

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore.model import kernel as K
from gearcore.model.simulate import (SimulationCancelled, SimulationError, derived, initial_state, max_step,
                                     pack, run_kernel, tolerances)


@pytest.fixture(scope="module")
def steady():
    return gearcore.simulate()


@pytest.fixture(scope="module")
def full():
    return gearcore.simulate(scenario="full")


def test_simulate_steady_sample_grid(steady):
    p = steady.params
    T = steady.meta["T"]
    n = p.show_mesh * p.samples_per_mesh
    assert len(steady) == n
    k = np.arange(n)
    # MODEL.md 11: t_k = settle_mesh*T + k*T/samples_per_mesh, exactly on the grid
    assert_allclose(steady.t, p.settle_mesh * T + k * T / p.samples_per_mesh, rtol=0, atol=1e-15)
    assert set(np.unique(steady.period)) == {4}


def test_simulate_full_sample_grid_and_periods(full):
    p = full.params
    dt = full.meta["T"] / p.samples_per_mesh
    t_end = p.t_runup + p.t_free + p.t_ramp + p.t_const
    assert full.t[0] == 0.0
    assert_allclose(np.diff(full.t), dt, rtol=1e-9)
    assert full.t[-1] <= t_end + 1e-12 and full.t[-1] + dt > t_end
    b1, b2, b3 = p.t_runup, p.t_runup + p.t_free, p.t_runup + p.t_free + p.t_ramp
    expected = np.where(full.t < b1, 1, np.where(full.t < b2, 2, np.where(full.t < b3, 3, 4)))
    assert np.array_equal(full.period, expected)


def test_full_starts_from_rest_with_nan_normalised_outputs(full):
    # at rest there is no input moment: Kd1 and Ad are NaN (MODEL.md 11), Kd is 0
    assert full.w1[0] == 0.0 and full.F[0] == 0.0
    assert math.isnan(full.Kd1[0]) and math.isnan(full.Ad[0])
    assert np.isfinite(full.Kd).all() and np.isfinite(full.Da).all() and np.isfinite(full.Dv).all()


def test_full_reaches_operating_speed(full):
    # period 4 under nominal load: the motor runs at the operating point w_op (Kloss root)
    w1 = full.select(period=4).w1
    assert_allclose(np.mean(w1[len(w1) // 2:]), full.meta["w_op"], rtol=2e-3)


def test_tau_and_tooth_follow_mesh_position(steady):
    # tooth counts mesh periods modulo z1 and tau grows by about 1/samples_per_mesh per sample
    z1 = steady.params.z1
    dtau = np.mod(np.diff(steady.tau), 1.0)
    assert_allclose(dtau, 1.0 / steady.params.samples_per_mesh, rtol=0.02)
    wraps = np.diff(steady.tau) < 0
    assert np.array_equal(np.mod(np.diff(steady.tooth.astype(int)), z1) == 1, wraps)


def test_outputs_follow_their_definitions(steady):
    m = steady.meta
    assert_allclose(steady.Kd, steady.F / m["F_nom"], rtol=1e-14)
    # Dv is the integrated mesh velocity itself; w3 is rebuilt from it (to rounding of r1*w2)
    assert_allclose(steady.Dv, m["r2"] * steady.w3 - m["r1"] * steady.w2, rtol=1e-12,
                    atol=1e-13 * m["r1"] * m["w_op"])
    assert_allclose(steady.Kd1, steady.F * m["r1"] / (steady.M1 + steady.M_h), rtol=1e-12)
    assert_allclose(steady.Ad, (m["A"] + steady.Da * m["r1"]) / (steady.M1 + steady.M_h), rtol=1e-12)
    # A = "auto": 1.05 times the largest negative Da*r1 of period 4, so Ad stays positive
    assert_allclose(m["A"], 1.05 * max(0.0, -np.min(steady.Da * m["r1"])), rtol=1e-12)
    assert steady.Ad.min() > 0


def test_Da_integrates_to_Dv():
    # Da comes from the equations of motion, not by differencing: its time integral must
    # still give the change of Dv (Simpson's rule on a fine sample grid, which resolves the
    # fast friction reversal at the pitch point)
    from scipy.integrate import cumulative_simpson

    r = gearcore.simulate(samples_per_mesh=2048, show_mesh=3, rtol=1e-9)
    dv = cumulative_simpson(r.Da, x=r.t, initial=0.0)
    scale = r.Dv.max() - r.Dv.min()
    assert np.max(np.abs(dv - (r.Dv - r.Dv[0]))) < 2e-4 * scale


def test_A_given_as_number():
    r = gearcore.simulate(A=100.0)
    assert r.meta["A"] == 100.0
    assert_allclose(r.Ad, (100.0 + r.Da * r.meta["r1"]) / (r.M1 + r.M_h), rtol=1e-12)


def test_select_period_and_window(full):
    four = full.select(period=4)
    assert set(np.unique(four.period)) == {4} and len(four) == np.sum(full.period == 4)
    w = full.select(t_min=0.2, t_max=0.3)
    assert w.t.min() >= 0.2 and w.t.max() <= 0.3
    with pytest.raises(ValueError, match="period"):
        full.select(period=5)


def test_summary_per_period(full):
    s = full.summary()
    assert set(s) == {"1", "2", "3", "4"}
    four = full.select(period=4)
    assert s["4"]["Kd"]["max"] == four.Kd.max()
    assert_allclose(s["4"]["Da"]["rms"], np.sqrt(np.mean(four.Da ** 2)))
    # Kd1 at rest is NaN and skipped, not propagated
    assert math.isfinite(s["1"]["Kd1"]["min"])


def test_npz_round_trip(tmp_path, steady):
    path = tmp_path / "run.npz"
    steady.to_npz(path)
    with np.load(path, allow_pickle=False) as data:
        assert set(gearcore.SIGNALS) <= set(data.files)
        meta = json.loads(str(data["meta"]))
    assert meta["T"] == steady.meta["T"] and meta["params"] == steady.params.to_dict()
    back = gearcore.Result.from_npz(path)
    for name in gearcore.SIGNALS:
        assert np.array_equal(back[name], steady[name], equal_nan=True)


def test_csv_round_trip(tmp_path, steady):
    path = tmp_path / "run.csv"
    steady.to_csv(path)
    data = np.genfromtxt(path, delimiter=",", skip_header=1, names=True)
    assert data.dtype.names == gearcore.SIGNALS
    assert_allclose(data["Kd"], steady.Kd, rtol=1e-15)
    assert np.array_equal(data["tooth"], steady.tooth)


def test_meta_holds_solver_statistics(steady):
    s = steady.meta["solver"]
    assert s["accepted_steps"] > 0 and s["rhs_evaluations"] >= 6 * s["accepted_steps"]
    assert s["wall_time_s"] > 0
    for key in ("r1", "r2", "u", "F_nom", "C_m", "w_op", "T", "natural_frequencies_hz",
                "mesh_mode", "T_n", "N", "A"):
        assert key in steady.meta


def test_same_parameters_same_arrays():
    a = gearcore.simulate(r=0.5, seed=3)
    b = gearcore.simulate(r=0.5, seed=3)
    for name in gearcore.SIGNALS:
        assert np.array_equal(a[name], b[name], equal_nan=True)


def test_overrides_and_dict_params():
    p = gearcore.GearboxParams(C_s=0.0)
    a = gearcore.simulate(p, l_um=50.0)
    b = gearcore.simulate({"C_s": 0.0, "l_um": 50.0})
    assert a.params == b.params and np.array_equal(a.Kd, b.Kd)
    assert p.l_um == 100.0  # the caller's object is not changed


def test_unknown_scenario_is_an_error():
    with pytest.raises(ValueError, match="scenario 'fast'.*steady, full"):
        gearcore.simulate(scenario="fast")


def test_bad_override_names_parameter():
    with pytest.raises(ValueError, match="'C_s'.*0 <= C_s <= 100000"):
        gearcore.simulate(C_s=-1.0)


def test_step_budget_stops_with_reason():
    with pytest.raises(SimulationError) as info:
        gearcore.simulate(max_steps=200)
    assert info.value.reason == "step budget" and info.value.t > 0
    assert "step budget" in str(info.value) and "t =" in str(info.value)


def test_wall_time_limit_stops_with_reason():
    with pytest.raises(SimulationError) as info:
        gearcore.simulate(scenario="full", max_seconds=1e-4)
    assert info.value.reason == "wall time"
    assert 0 < info.value.t < 4.0


def test_progress_reports_and_cancels():
    seen = []
    gearcore.simulate(scenario="full", progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) > 5
    with pytest.raises(SimulationCancelled):
        gearcore.simulate(scenario="full", progress=lambda f: f < 0.3)


def test_non_finite_state_stops_with_reason():
    p = gearcore.GearboxParams()
    d = derived(p)
    P, e, f, pits = pack(p, "steady", d)
    z0 = initial_state(p, "steady", d, P, e, f, pits)
    P[K.P_C] = math.inf  # an impossible stiffness makes the force infinite
    t_out = np.linspace(0.0, 10 * d["T"], 100)
    with pytest.raises(SimulationError) as info:
        run_kernel(P, e, f, pits, z0, t_out, rtol=1e-6, atol=tolerances(p, d, 1e-6),
                   h_max=max_step(d))
    assert info.value.reason == "non-finite state"


def test_first_sample_of_steady_starts_at_operating_point():
    # MODEL.md 10: tooth 0 enters mesh at tau = 0 and the static mesh force is F_nom
    r = gearcore.simulate(settle_mesh=0, show_mesh=1, g=0.0, e1_um=0.0, mu=0.0)
    assert r.tau[0] == 0.0 and r.tooth[0] == 0
    assert_allclose(r.Kd[0], 1.0, rtol=1e-12)
    assert_allclose(r.w2[0], r.meta["w_op"], rtol=1e-15)
