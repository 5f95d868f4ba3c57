"""GearboxParams: validation, messages, round trips, presets and defaults (MODEL.md 3-13).

Every bad input must raise ValueError whose message names the parameter and
what is allowed; a rejected change must leave the object as it was.
"""

import inspect
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore import GearboxParams, preset, presets
from gearcore.model.params import MAX_FAULTS, MAX_PARAMS_FILE_BYTES
from gearcore.model.simulate import derived

NUMERIC = [n for n in GearboxParams.names() if n not in ("A", "faults")]


def _raises(match_parts, fn, *args, **kwargs):
    """Call fn, expect ValueError, and check every fragment is in the message."""
    with pytest.raises(ValueError) as info:
        fn(*args, **kwargs)
    msg = str(info.value)
    for part in match_parts:
        assert part in msg, f"{part!r} not in message {msg!r}"
    return msg


# ---------------------------------------------------------------------------
# Out of bounds
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name, value, allowed", [
    ("z1", 7, "8 <= z1 <= 150"),
    ("z1", 151, "8 <= z1 <= 150"),
    ("z2", 401, "8 <= z2 <= 400"),
    ("module_mm", 0.4, "0.5 <= module_mm <= 30"),
    ("k1", 99.0, "100 <= k1 <= 1e+09"),
    ("k2", 2e9, "100 <= k2 <= 1e+09"),
    ("I_s", 0.0, "1e-05 <= I_s <= 1000"),
    ("C", 1e12, "1e+06 <= C <= 1e+11"),
    ("g", 0.81, "0 <= g <= 0.8"),
    ("g", -0.01, "0 <= g <= 0.8"),
    ("mu", 0.31, "0 <= mu <= 0.3"),
    ("l_um", -1.0, "0 <= l_um <= 500"),
    ("e1_um", -100.5, "-100 <= e1_um <= 100"),
    ("e1_um", 100.5, "-100 <= e1_um <= 100"),
    ("r", 1.01, "0 <= r <= 1"),
    ("seed", -1, "0 <= seed"),
    ("samples_per_mesh", 3, "4 <= samples_per_mesh <= 2048"),
    ("show_mesh", 0, "1 <= show_mesh <= 5000"),
    # exclusive bounds
    ("a_e", 0.0, "0 < a_e < 1"),
    ("a_e", 1.0, "0 < a_e < 1"),
    ("breakdown_ratio", 1.0, "1 < breakdown_ratio <= 5"),
    ("breakdown_ratio", 5.01, "1 < breakdown_ratio <= 5"),
    ("load_factor", 0.0, "0.01 <= load_factor <= 3"),
    ("load_factor", 3.01, "0.01 <= load_factor <= 3"),
    ("t_runup", 0.0, "0 < t_runup <= 10"),
    ("t_const", 0.0, "0 < t_const <= 10"),
])
def test_params_out_of_bounds(name, value, allowed):
    _raises([f"'{name}'", "out of range", allowed], GearboxParams, **{name: value})


@pytest.mark.parametrize("name, value", [("a_e", 1e-9), ("a_e", 1 - 1e-9),
                                         ("breakdown_ratio", 1.0 + 1e-9), ("load_factor", 0.01),
                                         ("g", 0.8), ("mu", 0.0), ("e1_um", -100.0)])
def test_params_just_inside_bounds_accepted(name, value):
    assert getattr(GearboxParams(**{name: value}), name) == value


def test_params_out_of_bounds_message_shows_exact_integer_bound():
    _raises(["0 <= seed <= 4294967295"], GearboxParams, seed=-1)


# ---------------------------------------------------------------------------
# Wrong type, NaN, infinity
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name, value, kind", [
    ("k1", "1e5", "a number"),
    ("C_s", "50", "a number"),
    ("k1", None, "a number"),
    ("k1", [2e5], "a number"),
    ("z1", 20.5, "an integer"),
    ("z1", 20.0, "an integer"),
    ("z1", "20", "an integer"),
    ("seed", 1.5, "an integer"),
    ("z1", True, "an integer"),
    ("mu", True, "a number"),
    ("k2", False, "a number"),
])
def test_params_wrong_type(name, value, kind):
    lo, hi = GearboxParams.param[name].bounds
    _raises([f"'{name}'", f"must be {kind}", "allowed", f"{lo:g}", name], GearboxParams,
            **{name: value})


@pytest.mark.parametrize("name", ["k1", "C", "e1_um", "mu", "t_runup", "n_sync_rpm"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_params_nonfinite(name, value):
    _raises([f"'{name}'", "finite", "allowed"], GearboxParams, **{name: value})


@pytest.mark.parametrize("name", ["z1", "seed"])
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_params_nonfinite_integer(name, value):
    _raises([f"'{name}'", "integer", "allowed"], GearboxParams, **{name: value})


@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf, "Auto", "", True, None, [1.0]])
def test_params_A_bad(value):
    _raises(["'A'", '"auto"', ">= 0"], GearboxParams, A=value)


@pytest.mark.parametrize("value", ["auto", 0, 0.0, 12.5, 1e4])
def test_params_A_good(value):
    assert GearboxParams(A=value).A == value


# ---------------------------------------------------------------------------
# Cross-conditions
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("changes, parts", [
    ({"a_k": 0.4}, ["a_k", "b_k", "a_k <= b_k <= c_k"]),
    ({"b_k": 0.2}, ["a_k", "b_k", "a_k <= b_k <= c_k"]),
    ({"c_k": 0.3}, ["b_k", "c_k", "a_k <= b_k <= c_k"]),
    ({"b_k": 0.7}, ["b_k", "c_k", "a_k <= b_k <= c_k"]),
    ({"c_k": 0.95}, ["a_k, b_k, c_k", "c_k + (b_k - a_k) <= 1", "1.05"]),
    ({"a_k": 0.0, "b_k": 0.4, "c_k": 0.7}, ["c_k + (b_k - a_k) <= 1", "1.1"]),
])
def test_params_condition_stiffness_shape(changes, parts):
    _raises(parts, GearboxParams, **changes)


@pytest.mark.parametrize("changes", [{"a_k": 0.2, "b_k": 0.3, "c_k": 0.9},   # exactly 1
                                     {"a_k": 0.5, "b_k": 0.5, "c_k": 0.5},   # steps, no plateau
                                     {"a_k": 0.2, "b_k": 0.2, "c_k": 0.8}])  # steps
def test_params_condition_stiffness_shape_edges_accepted(changes):
    GearboxParams(**changes)


@pytest.mark.parametrize("n_rated", [1000.0, 1200.0])
def test_params_condition_rated_below_sync(n_rated):
    _raises(["n_rated_rpm", "n_sync_rpm", "n_rated_rpm < n_sync_rpm"], GearboxParams,
            n_rated_rpm=n_rated)


def test_params_condition_sync_lowered_below_rated():
    _raises(["n_rated_rpm < n_sync_rpm"], GearboxParams, n_sync_rpm=900.0)


@pytest.mark.parametrize("changes", [{"load_factor": 2.5}, {"load_factor": 3.0},
                                     {"load_factor": 1.5, "breakdown_ratio": 1.2}])
def test_params_condition_load_below_breakdown(changes):
    _raises(["'load_factor'", "load_factor < breakdown_ratio"], GearboxParams, **changes)


@pytest.mark.parametrize("changes", [
    {"load_factor": 1.956933819280975, "n_sync_rpm": 5446.342025826417},   # found by hypothesis
    {"n_sync_rpm": 6000.0, "n_rated_rpm": 100.0, "load_factor": 1.5},
])
def test_params_condition_motor_turns_forwards(changes):
    # slip s = s_b*(q - sqrt(q^2 - 1)) >= 1 would put the operating point at or below
    # standstill: a negative mesh period and an empty sample grid otherwise
    v = GearboxParams().to_dict() | changes
    lam, lf = v["breakdown_ratio"], v["load_factor"]
    s_b = (1 - v["n_rated_rpm"] / v["n_sync_rpm"]) * (lam + math.sqrt(lam**2 - 1))
    q = lam / lf
    assert s_b * (q - math.sqrt(q**2 - 1)) >= 1.0       # the case is what it claims to be
    _raises(["n_rated_rpm", "n_sync_rpm", "load_factor", "operating slip < 1"], GearboxParams, **changes)


def test_params_condition_motor_slip_just_below_one_runs():
    # the same motor at a lighter load turns forwards, and simulate gives a positive period
    from gearcore import simulate
    p = GearboxParams(n_sync_rpm=5446.342025826417, load_factor=0.5)
    r = simulate(p)
    assert r.meta["T"] > 0 and np.isfinite(r.Kd).all()


def test_params_condition_breakdown_ratio_above_one():
    # the cross-condition of MODEL.md 9 (sqrt(lambda^2 - 1)); the bound is exclusive
    _raises(["'breakdown_ratio'", "1 < breakdown_ratio"], GearboxParams, breakdown_ratio=1.0,
            load_factor=0.5)


def _arms(z1, z2, pp=0.5, b_k=0.35, c_k=0.65, m=8e-3, alpha_deg=20.0):
    a = math.radians(alpha_deg)
    r1, r2 = m * z1 / 2 * math.cos(a), m * z2 / 2 * math.cos(a)
    p_b = 2 * math.pi * r1 / z1
    return r1 * math.tan(a) - (1 + pp - c_k) * p_b, r2 * math.tan(a) - (1 + b_k - pp) * p_b


def test_params_condition_friction_arm_pinion():
    # hand check: with the default shape the pinion arm needs z1 > 14.67 (8 mm, 20 deg)
    assert _arms(14, 60)[0] < 0 < _arms(15, 60)[0]
    GearboxParams(z1=15)
    _raises(["pitch_point", "c_k", "z1", "pressure_angle_deg", "pinion friction arm",
             "r1*tan(alpha) > (1 + pitch_point - c_k)*p_b"], GearboxParams, z1=14)


def test_params_condition_friction_arm_wheel():
    assert _arms(20, 14)[1] < 0 < _arms(20, 15)[1]
    GearboxParams(z2=15)
    _raises(["pitch_point", "b_k", "z2", "wheel friction arm",
             "r2*tan(alpha) > (1 + b_k - pitch_point)*p_b"], GearboxParams, z2=14)


def test_params_condition_friction_arm_pitch_point():
    assert _arms(20, 60, pp=1.0)[0] < 0
    _raises(["pinion friction arm"], GearboxParams, pitch_point=1.0)


# ---------------------------------------------------------------------------
# Faults
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("tooth", [20, 25])
def test_params_fault_tooth_outside(tooth):
    _raises(["'faults[0].tooth'", "0 <= tooth <= 19", "z1 = 20"], GearboxParams,
            faults=[{"kind": "broken", "tooth": tooth}])


def test_params_fault_tooth_negative():
    _raises(["'faults[0].tooth'", "= -1", "out of range", "0 <= tooth"], GearboxParams,
            faults=[{"kind": "broken", "tooth": -1}])


def test_params_fault_tooth_negative_message_gives_z1():
    msg = _raises(["0 <= tooth <= 19", "z1 = 20"], GearboxParams,
                  faults=[{"kind": "broken", "tooth": -1}])
    assert "None" not in msg


def test_params_fault_tooth_outside_after_z1_change():
    p = GearboxParams(faults=[{"kind": "stiffness", "tooth": 17, "factor": 0.25}])
    before = p.to_dict()
    _raises(["'faults[0].tooth'", "0 <= tooth <= 15"], setattr, p, "z1", 16)
    assert p.to_dict() == before
    _raises(["'faults[0].tooth'", "0 <= tooth <= 15"], p.update, z1=16)
    assert p.to_dict() == before
    _raises(["'faults[0].tooth'"], GearboxParams, z1=16, faults=before["faults"])
    p.update(z1=18)  # tooth 17 still exists
    assert p.z1 == 18


def test_params_fault_tooth_second_entry_named():
    _raises(["'faults[1].tooth'"], GearboxParams,
            faults=[{"kind": "broken", "tooth": 1}, {"kind": "broken", "tooth": 99}])


@pytest.mark.parametrize("start, end", [(0.5, 0.5), (0.6, 0.4), (0.0, 0.0)])
def test_params_fault_pitting_start_before_end(start, end):
    _raises(["'faults[0].start'", "'faults[0].end'", "0 <= start < end <= 1"], GearboxParams,
            faults=[{"kind": "pitting", "tooth": 2, "depth_um": 5.0, "start": start, "end": end}])


@pytest.mark.parametrize("key, value, allowed", [("start", -0.1, "0 <= start <= 1"),
                                                 ("end", 1.2, "0 <= end <= 1"),
                                                 ("depth_um", -1.0, "0 <= depth_um <= 1000")])
def test_params_fault_pitting_out_of_range(key, value, allowed):
    f = {"kind": "pitting", "tooth": 2, "depth_um": 5.0, "start": 0.2, "end": 0.6, key: value}
    _raises([f"'faults[0].{key}'", allowed], GearboxParams, faults=[f])


@pytest.mark.parametrize("factor", [-0.1, 1.5])
def test_params_fault_factor_out_of_range(factor):
    _raises(["'faults[0].factor'", "0 <= factor <= 1"], GearboxParams,
            faults=[{"kind": "stiffness", "tooth": 3, "factor": factor}])


def test_params_fault_unknown_kind():
    _raises(["'faults[0].kind'", "'bogus'", "'stiffness'", "'broken'", "'pitting'"],
            GearboxParams, faults=[{"kind": "bogus", "tooth": 1}])


def test_params_fault_kind_missing():
    _raises(["'faults[0].kind'", "'stiffness'"], GearboxParams, faults=[{"tooth": 1}])


@pytest.mark.parametrize("fault, key", [
    ({"kind": "broken"}, "tooth"),
    ({"kind": "stiffness", "tooth": 1}, "factor"),
    ({"kind": "pitting", "tooth": 1, "depth_um": 5.0, "start": 0.1}, "end"),
])
def test_params_fault_missing_key(fault, key):
    _raises([f"'faults[0].{key}'", "missing", fault["kind"]], GearboxParams, faults=[fault])


@pytest.mark.parametrize("fault, key", [
    ({"kind": "broken", "tooth": 1, "factor": 0.5}, "factor"),
    ({"kind": "stiffness", "tooth": 1, "factor": 0.5, "depth_um": 1.0}, "depth_um"),
])
def test_params_fault_extra_key(fault, key):
    _raises([f"'faults[0].{key}'", "not known", "allowed keys"], GearboxParams, faults=[fault])


@pytest.mark.parametrize("fault, key, kind", [
    ({"kind": "broken", "tooth": 1.0}, "tooth", "integer"),
    ({"kind": "broken", "tooth": True}, "tooth", "finite number"),
    ({"kind": "stiffness", "tooth": 1, "factor": "0.5"}, "factor", "finite number"),
    ({"kind": "stiffness", "tooth": 1, "factor": math.nan}, "factor", "finite number"),
])
def test_params_fault_wrong_type(fault, key, kind):
    _raises([f"'faults[0].{key}'", kind], GearboxParams, faults=[fault])


@pytest.mark.parametrize("faults, parts", [
    ({"kind": "broken", "tooth": 1}, ["'faults'", "list"]),
    ("[]", ["'faults'", "list"]),
    (["broken"], ["'faults[0]'", "object"]),
    ([{"kind": "broken", "tooth": 1}] * (MAX_FAULTS + 1), ["'faults'", f"at most {MAX_FAULTS}"]),
])
def test_params_faults_malformed(faults, parts):
    _raises(parts, GearboxParams, faults=faults)


# ---------------------------------------------------------------------------
# Unknown names
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("key, hint", [("bogus", None), ("z_1", "z1"), ("k_1", "k1"),
                                       ("module", "module_mm"),
                                       ("name", None)])
def test_params_unknown_key(key, hint):
    parts = [f"'{key}'", "Unknown parameter", "known parameters: z1"]
    if hint:
        parts.append(f"did you mean '{hint}'")
    _raises(parts, GearboxParams.from_dict, {key: 1})
    _raises(parts, GearboxParams, **{key: 1})
    p = GearboxParams()
    _raises(parts, p.update, **{key: 1})
    assert p == GearboxParams()


@pytest.mark.parametrize("values", [[1, 2], "z1=20", None, 3.0])
def test_params_from_dict_not_a_mapping(values):
    _raises(["JSON object", "name: value"], GearboxParams.from_dict, values)


# ---------------------------------------------------------------------------
# Rejected changes leave the object as it was
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name, value", [("k1", -5.0), ("z1", 20.5), ("mu", math.nan),
                                         ("a_k", 0.5), ("n_rated_rpm", 1000.0),
                                         ("load_factor", 2.6), ("z1", 10), ("A", -1.0),
                                         ("faults", [{"kind": "broken", "tooth": 20}])])
def test_params_rejected_setattr_leaves_unchanged(name, value):
    p = GearboxParams(k1=3e5, faults=[{"kind": "broken", "tooth": 2}])
    before = p.to_dict()
    with pytest.raises(ValueError):
        setattr(p, name, value)
    assert p.to_dict() == before


def test_params_rejected_update_leaves_unchanged():
    p = GearboxParams(e1_um=-3.0)
    before = p.to_dict()
    # the first two changes are valid alone; the last one breaks a cross-condition
    with pytest.raises(ValueError, match="a_k <= b_k <= c_k"):
        p.update(k1=3e5, z2=61, a_k=0.5)
    assert p.to_dict() == before
    with pytest.raises(ValueError, match="'mu'"):
        p.update(k1=3e5, mu=1.0)
    assert p.to_dict() == before
    with pytest.raises(ValueError):
        p.param.update(a_k=0.5)  # param's own path is checked too
    assert p.to_dict() == before


def test_params_update_checks_changes_together():
    # a_k <= b_k <= c_k holds only after all three change: update() must accept it
    p = GearboxParams()
    p.update(a_k=0.4, b_k=0.45, c_k=0.5)
    assert (p.a_k, p.b_k, p.c_k) == (0.4, 0.45, 0.5)
    with pytest.raises(ValueError):
        p.a_k = 0.6


def test_params_to_dict_is_a_copy():
    p = GearboxParams(faults=[{"kind": "broken", "tooth": 2}])
    d = p.to_dict()
    d["faults"].append({"kind": "broken", "tooth": 3})
    d["faults"][0]["tooth"] = 5
    assert p.faults == [{"kind": "broken", "tooth": 2}]


def test_params_constructor_copies_faults():
    faults = [{"kind": "broken", "tooth": 2}]
    p = GearboxParams(faults=faults)
    faults[0]["tooth"] = 99
    assert p.faults == [{"kind": "broken", "tooth": 2}]
    assert GearboxParams().faults == []  # the class default is not shared


@pytest.mark.parametrize("values", [{}, {"e1_um": 5, "seed": np.int64(3)},
                                    {"faults": [{"kind": "pitting", "tooth": 1, "depth_um": 4.0,
                                                 "start": 0.1, "end": 0.3}], "A": 2.5}])
def test_params_validated_is_from_dict_to_dict(values):
    # the values-only check (a sweep's runs) gives what building the object gives
    v = GearboxParams.validated(values)
    assert v == GearboxParams.from_dict(values).to_dict()
    assert list(v) == GearboxParams.names()
    assert [type(x) for x in v.values()] == [type(x) for x in GearboxParams.from_dict(values).to_dict().values()]


@pytest.mark.parametrize("values", [{"k1": -5.0}, {"z1": 20.5}, {"a_k": 0.5}, {"nope": 1},
                                    {"faults": [{"kind": "broken", "tooth": 20}]}, [1, 2]])
def test_params_validated_rejects_as_the_constructor(values):
    with pytest.raises(ValueError) as a:
        GearboxParams.from_dict(values)
    with pytest.raises(ValueError) as b:
        GearboxParams.validated(values)
    assert str(a.value) == str(b.value)


def test_params_validated_copies_faults():
    faults = [{"kind": "broken", "tooth": 2}]
    v = GearboxParams.validated({"faults": faults})
    faults[0]["tooth"] = 99
    assert v["faults"] == [{"kind": "broken", "tooth": 2}]


# ---------------------------------------------------------------------------
# Round trips
# ---------------------------------------------------------------------------
FAULTS = [
    {"kind": "stiffness", "tooth": 3, "factor": 0.25},
    {"kind": "broken", "tooth": 7},
    {"kind": "pitting", "tooth": 11, "depth_um": 4.5, "start": 0.2, "end": 0.6},
    {"kind": "pitting", "tooth": 11, "depth_um": 0.1 + 0.2, "start": 0.1 + 0.2, "end": 0.7},
]
ROUND_TRIP_CASES = [
    {},
    {"g": 0.1 + 0.2, "e1_um": -7.3, "mu": 0.1 / 3, "k1": 1.0 / 3.0 * 1e6},
    {"faults": FAULTS, "A": 12.5, "seed": 4294967295, "r": 0.3},
    {"A": 0, "e1_um": -100.0, "z1": 23, "z2": 71},
    {"A": 1e-300, "C_s": 0.0, "l_um": 0.0},
]


@pytest.mark.parametrize("changes", ROUND_TRIP_CASES)
def test_params_round_trip_dict(changes):
    p = GearboxParams(**changes)
    d = p.to_dict()
    q = GearboxParams.from_dict(d)
    assert q == p
    assert q.to_dict() == d
    for k, v in changes.items():
        assert d[k] == v and type(d[k]) is type(v)


@pytest.mark.parametrize("changes", ROUND_TRIP_CASES)
def test_params_round_trip_json_text(changes):
    p = GearboxParams(**changes)
    text = p.to_json()
    q = GearboxParams.from_json(text)
    assert q == p
    assert q.to_dict() == p.to_dict()
    assert json.loads(text) == p.to_dict()


@pytest.mark.parametrize("changes", ROUND_TRIP_CASES)
def test_params_round_trip_json_file(changes, tmp_path):
    p = GearboxParams(**changes)
    path = tmp_path / "p.json"
    text = p.to_json(path)
    assert path.read_text() == text + "\n"
    for source in (path, str(path)):
        q = GearboxParams.from_json(source)
        assert q == p
        assert q.to_dict() == p.to_dict()


def test_params_round_trip_exact_float():
    p = GearboxParams.from_json(GearboxParams(g=0.1 + 0.2).to_json())
    assert p.g == 0.30000000000000004
    assert GearboxParams(g=0.1 + 0.2) != GearboxParams(g=0.3)


def test_params_json_partial_file_takes_defaults(tmp_path):
    path = tmp_path / "p.json"
    path.write_text('{"k1": 3e5, "faults": [{"kind": "broken", "tooth": 4}]}')
    p = GearboxParams.from_json(path)
    assert p == GearboxParams(k1=3e5, faults=[{"kind": "broken", "tooth": 4}])


def test_params_numpy_scalars_round_trip():
    p = GearboxParams(z1=np.int64(21), seed=np.int64(3), k1=np.float32(2e5))
    q = GearboxParams.from_json(p.to_json())
    assert q == p


def test_params_json_too_large(tmp_path):
    path = tmp_path / "big.json"
    path.write_text("{" + " " * MAX_PARAMS_FILE_BYTES + "}")
    _raises([str(path), "bytes", f"at most {MAX_PARAMS_FILE_BYTES}"], GearboxParams.from_json,
            path)
    _raises(["at most", str(MAX_PARAMS_FILE_BYTES)], GearboxParams.from_json,
            "{" + " " * MAX_PARAMS_FILE_BYTES + "}")


def test_params_json_deeply_nested(tmp_path):
    n = 100_000
    text = '{"faults": ' + "[" * n + "]" * n + "}"
    path = tmp_path / "deep.json"
    path.write_text(text)
    _raises(["nested too deeply"], GearboxParams.from_json, path)
    _raises(["nested too deeply"], GearboxParams.from_json, text)


def test_params_json_shallow_nesting_is_a_faults_error():
    _raises(["'faults[0]'", "object"], GearboxParams.from_json, '{"faults": [[[]]]}')


@pytest.mark.parametrize("content", ["[1, 2]", '"hello"', "3", "null"])
def test_params_json_file_not_an_object(content, tmp_path):
    path = tmp_path / "p.json"
    path.write_text(content)
    _raises(["JSON object", "name: value"], GearboxParams.from_json, path)


@pytest.mark.parametrize("text, part", [("[1, 2]", "JSON object"), ('"hello"', "JSON object"),
                                        ("", "JSON")])
def test_params_json_text_not_an_object(text, part):
    msg = _raises([part], GearboxParams.from_json, text)
    assert "cannot be read" not in msg


@pytest.mark.parametrize("content, where", [("{bad", "line 1, column 2"),
                                            ('{\n  "k1": 3e5,\n}', "line 3, column 1"),
                                            ("", "line 1, column 1")])
def test_params_json_invalid(content, where, tmp_path):
    path = tmp_path / "p.json"
    path.write_text(content)
    _raises(["not valid JSON", where], GearboxParams.from_json, path)


def test_params_json_values_validated():
    _raises(["'k1'", "finite"], GearboxParams.from_json, '{"k1": NaN}')
    _raises(["'k1'", "finite"], GearboxParams.from_json, '{"k1": -Infinity}')
    _raises(["'z1'", "integer"], GearboxParams.from_json, '{"z1": 20.0}')
    _raises(["'k1'", "number"], GearboxParams.from_json, '{"k1": "2e5"}')
    _raises(["'bogus'"], GearboxParams.from_json, '{"bogus": 1}')


def test_params_json_missing_file(tmp_path):
    path = tmp_path / "none.json"
    _raises([str(path), "cannot be read"], GearboxParams.from_json, path)
    _raises(["cannot be read"], GearboxParams.from_json, tmp_path)  # a directory


# ---------------------------------------------------------------------------
# Presets
# ---------------------------------------------------------------------------
def test_preset_default_equals_defaults():
    assert preset("default") == GearboxParams()
    assert preset("default", k1=3e5) == GearboxParams(k1=3e5)


def test_presets_listing():
    names = presets()
    assert set(names) >= {"default", "chaari2012"}
    assert all(isinstance(v, str) and v for v in names.values())
    assert set(gearcore.PRESETS) == set(names)


def test_preset_unknown_lists_names():
    msg = _raises(["'nope'", "allowed"], preset, "nope")
    for name in gearcore.PRESETS:
        assert name in msg


def test_preset_overrides_validated():
    _raises(["'k1'"], preset, "chaari2012", k1=-1.0)
    _raises(["'bogus'"], preset, "chaari2012", bogus=1.0)


# MODEL.md section 13, second table, value by value
CHAARI2012 = {
    "z1": 20, "z2": 40, "module_mm": 3.0,
    "I_s": 4.3e-3, "I_1p": 2.7e-4, "I_2p": 2.7e-3, "I_m": 4.5e-3,
    "k1": 1e5, "k2": 1e5, "C": 2.1e8, "g": 0.614,
    "C_h": 845.0, "C_s": 0.0, "l_um": 20.0, "e1_um": 2.0,
    "n_sync_rpm": 1500.0, "n_rated_rpm": 1470.0, "M_rated": 13.0, "breakdown_ratio": 2.46,
}


@pytest.mark.parametrize("name", GearboxParams.names())
def test_preset_chaari2012_values(name):
    p = preset("chaari2012")
    expected = CHAARI2012.get(name, GearboxParams.param[name].default)  # "everything else as default"
    assert getattr(p, name) == expected


def test_preset_chaari2012_single_contact_stiffness():
    p = preset("chaari2012")
    assert_allclose(p.C * (1 - p.g), 0.81e8, rtol=2e-3)  # MODEL.md: 0.81e8 N/m


def test_preset_chaari2012_mesh_damping_ratio():
    # zeta = C_h / (2 sqrt(k m_eq)), m_eq = 1/(r1^2/I_1p + r2^2/I_2p), k = 1.5e8 N/m
    p = preset("chaari2012")
    d = derived(p)
    m_eq = 1.0 / (d["r1"] ** 2 / p.I_1p + d["r2"] ** 2 / p.I_2p)
    assert_allclose(p.C_h / (2 * math.sqrt(1.5e8 * m_eq)), 0.07, atol=0.002)


def test_preset_chaari2012_natural_frequencies_constant_stiffness():
    m = gearcore.modes(preset("chaari2012", g=0.0, C=1.5e8))
    assert_allclose(m.frequencies_hz, [0.0, 694.0, 1755.0, 4854.0], rtol=2e-3, atol=1e-3)
    assert m.mesh_mode == 3


# ---------------------------------------------------------------------------
# Defaults (MODEL.md section 13) and derived numbers
# ---------------------------------------------------------------------------
DEFAULTS = {
    "z1": 20, "z2": 60, "module_mm": 8.0, "pressure_angle_deg": 20.0,
    "I_s": 0.8, "I_1p": 0.05, "I_2p": 4.0, "I_m": 20.0, "k1": 2.0e5, "k2": 5.0e6,
    "C_s": 50.0, "C": 2.0e9, "g": 0.4, "a_k": 0.25, "b_k": 0.35, "c_k": 0.65, "C_h": 1.6e4,
    "l_um": 100.0, "mu": 0.05, "v_eps": 0.01, "pitch_point": 0.5,
    "a_e": 0.5, "e1_um": 10.0, "r": 0.0, "seed": 0, "n_sync_rpm": 1000, "n_rated_rpm": 980,
    "M_rated": 1950, "breakdown_ratio": 2.5, "load_factor": 1.0, "idle_load_factor": 0.05,
    "t_runup": 1.0, "t_free": 0.5, "t_ramp": 1.0, "t_const": 1.0,
    "settle_mesh": 50, "show_mesh": 60, "samples_per_mesh": 128, "A": "auto", "faults": [],
}


def test_defaults_cover_every_parameter():
    assert set(DEFAULTS) == set(GearboxParams.names())


@pytest.mark.parametrize("name", sorted(DEFAULTS))
def test_defaults_value(name):
    assert getattr(GearboxParams(), name) == DEFAULTS[name]


@pytest.mark.parametrize("name", ["z1", "z2", "seed", "settle_mesh", "show_mesh", "samples_per_mesh"])
def test_defaults_integers_are_int(name):
    assert type(getattr(GearboxParams(), name)) is int


def test_defaults_derived_numbers():
    d = derived(GearboxParams())
    assert_allclose(d["r1"] * 1e3, 75.18, atol=0.005)
    assert_allclose(d["r2"] * 1e3, 225.53, atol=0.005)
    assert_allclose(d["r2"] / d["r1"], 3.0, rtol=1e-14)  # r2/r1 = z2/z1 exactly
    assert_allclose(d["F_nom"] / 1e3, 25.94, atol=0.005)
    assert_allclose(d["C_m"], 1.68e9, rtol=1e-12)
    assert_allclose(d["F_nom"] / d["C_m"] * 1e6, 15.4, atol=0.05)  # static deflection [um]
    assert_allclose(d["n_op_rpm"], 980.0, rtol=1e-12)
    assert_allclose(d["f_mesh"], 326.7, atol=0.05)


def test_defaults_natural_frequencies():
    m = gearcore.modes(GearboxParams())
    assert_allclose(m.frequencies_hz, [0.0, 79.0, 212.0, 2334.0], rtol=2e-3, atol=1e-3)
    assert m.mesh_mode == 3  # the last one is the mesh mode
    assert_allclose(m.f_mesh, 326.7, atol=0.05)
    assert m.N < 1  # under resonance, as in the paper's Fig. 2
    d = derived(GearboxParams())
    assert_allclose(d["natural_frequencies_hz"], m.frequencies_hz)
    assert_allclose(d["f_n"], m.f_n)


# ---------------------------------------------------------------------------
# Meta-tests (after python-control's kwargs_test)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", GearboxParams.names())
def test_meta_every_parameter_documented(name):
    par = GearboxParams.param[name]
    assert isinstance(par.doc, str) and par.doc.strip(), f"{name} has no doc"
    assert "unit" in (par.metadata or {}), f"{name} has no unit in metadata"
    if name in NUMERIC or name == "A":
        assert par.metadata["unit"].strip(), f"{name} has an empty unit (use '-' for none)"


@pytest.mark.parametrize("name", NUMERIC)
def test_meta_bounds_contain_default(name):
    par = GearboxParams.param[name]
    lo, hi = par.bounds
    inc_lo, inc_hi = par.inclusive_bounds
    v = par.default
    assert lo is not None and hi is not None, f"{name} needs both bounds (sliders use them)"
    assert (lo <= v if inc_lo else lo < v) and (v <= hi if inc_hi else v < hi), name
    par._validate(v)


def test_meta_names_match_model_spelling():
    # MODEL.md's names are the code's names: a few spot checks of the odd ones
    for name in ("I_1p", "I_2p", "C_s", "C_h", "e1_um", "l_um", "a_k", "M_rated"):
        assert name in GearboxParams.names()


def test_meta_docs_parameter_table_up_to_date():
    # docs/model.md's table is generated from the declaration; regenerate with
    # `python docs/gen_params_table.py --write` after changing a parameter
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "gen_params_table.py"
    if not path.exists():
        pytest.skip("docs/gen_params_table.py not present")
    spec = importlib.util.spec_from_file_location("gen_params_table", path)
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    block = gen.table()
    assert block.count("\n") == len(GearboxParams.names()) + 2
    text = gen.MODEL_MD.read_text()
    assert gen.replace_block(text, block) == text, "run python docs/gen_params_table.py --write"


def _public_callables():
    import gearcore.cli
    from gearcore.model import friction, kernel, mesh, modal, motor, params, result, scenarios
    from gearcore.model import simulate as sim

    for mod in (gearcore.cli, friction, kernel, mesh, modal, motor, params, result, scenarios, sim):
        for name, obj in vars(mod).items():
            fn = getattr(obj, "py_func", obj)  # numba dispatchers
            if inspect.isfunction(fn) and fn.__module__ == mod.__name__:
                yield f"{mod.__name__}.{name}", fn
            elif inspect.isclass(obj) and obj.__module__ == mod.__name__:
                for mname, m in vars(obj).items():
                    m = getattr(m, "__func__", m)
                    if inspect.isfunction(m):
                        yield f"{mod.__name__}.{name}.{mname}", m


def test_meta_no_mutable_default_arguments():
    bad = []
    for qual, fn in _public_callables():
        for par in inspect.signature(fn).parameters.values():
            if isinstance(par.default, (list, dict, set, bytearray)):
                bad.append(f"{qual}({par.name}=...)")
    assert not bad, bad


def test_parse_A_reads_auto_and_numbers_and_names_A_otherwise():
    from gearcore.model.params import parse_A
    assert parse_A("auto") == "auto"
    assert parse_A(" auto ") == "auto"
    assert parse_A("12.5") == 12.5
    with pytest.raises(ValueError, match=r"Parameter 'A' must be \"auto\" or a finite number"):
        parse_A("lots")


@pytest.mark.parametrize("key", ["factor", "depth_um", "start", "end"])
def test_fault_ranges_are_the_bounds_the_declaration_enforces(key):
    """FAULT_RANGES (what the dashboard's fault sliders span) is what a fault is checked against."""
    from gearcore.model.params import FAULT_RANGES
    lo, hi = FAULT_RANGES[key]
    base = ({"kind": "stiffness", "tooth": 1, "factor": 0.5} if key == "factor" else
            {"kind": "pitting", "tooth": 1, "depth_um": 10.0, "start": 0.2, "end": 0.8})
    edge = {"factor": hi, "depth_um": hi, "start": lo, "end": hi}[key]
    GearboxParams(faults=[{**base, key: edge}])
    outside = hi + 1e-9 if key != "start" else lo - 1e-9
    with pytest.raises(ValueError, match=rf"faults\[0\]\.{key}.*allowed: {lo:g} <= {key} <= {hi:g}"):
        GearboxParams(faults=[{**base, key: outside}])
