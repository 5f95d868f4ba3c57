"""Bad input is refused politely and changes nothing else (issue 6, item 5).

Three doors let a user's values in: the page's URL (`DashboardState.apply_query`),
an uploaded parameter file (`DashboardState.load_json`) and the command line's
``--params FILE``.  Through each, a value out of range, of the wrong type or
unknown, and a file that is malformed, too large or deeply nested, must give a
clear message (it names what is wrong, is short, and is no traceback) and leave
everything else as it was: the other parameters, the scenario, the requests sent
to the solver, the files on disk.

Last, a property test feeds random parameter dictionaries through
`GearboxParams.from_dict` and `gearcore.simulate(max_seconds=...)`: the answer is
a ValueError, a SimulationError or finite outputs (Kd1 and Ad NaN only where the
input moment vanishes, i.e. at rest), and it comes within the time limit.  Each
solve runs in a watchdog process that is killed past the limit, so a hang is
reported, not waited for.
"""

from __future__ import annotations

import io
import json
import math
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, event, example, given, note, settings, target
from hypothesis import strategies as st

import gearcore
from gearcore import GearboxParams
from gearcore.cli import main as cli_main
from gearcore.model.params import MAX_PARAMS_FILE_BYTES

from app import state as state_mod
from app.cost import cost_message, estimate_steps, STEP_BUDGET

ROOT = Path(__file__).resolve().parents[1]
DashboardState = state_mod.DashboardState

#: A message longer than this is no longer "clear" (the unknown-name message that
#: lists every parameter is about 500 characters).
MAX_MESSAGE_CHARS = 1200
DEFAULTS = {n: GearboxParams.param[n].default for n in GearboxParams.names()}
DEEP = 100_000  # far beyond Python's recursion limit
MEDIUM = 600  # below json's limit, beyond what recursive Python code survives with ease


# Known failures, each naming the file and what to change; strict, so a fix shows up
# as XPASS and the mark must go.

def known(reason):
    return pytest.mark.xfail(strict=True, reason=reason)


def nested_list(depth):
    return "[" * depth + "]" * depth


def assert_clear(message, *fragments):
    """A clear message: present, short, no traceback, naming each fragment."""
    assert message, "no message"
    assert len(message) <= MAX_MESSAGE_CHARS, f"message of {len(message)} characters: {message[:300]}..."
    assert "Traceback" not in message and "RecursionError" not in message, message
    for f in fragments:
        assert f in message, (f, message)


# ---------------------------------------------------------------------------
# URL values
# ---------------------------------------------------------------------------
def apply(query):
    s = DashboardState()
    before = len(s.requests)
    problems = s.apply_query(query)
    return s, problems, s.requests[before:]


def test_url_value_out_of_range_is_reported_and_the_rest_applied():
    s, problems, reqs = apply("C_s=999999&l_um=150")
    assert_clear(s.message, "C_s", "100000")
    assert s.message_kind == "warning"
    assert len(problems) == 1
    assert s.values["C_s"] == DEFAULTS["C_s"]
    assert s.values["l_um"] == 150.0
    others = {k: v for k, v in s.values.items() if k not in ("C_s", "l_um")}
    assert others == {k: v for k, v in DEFAULTS.items() if k not in ("C_s", "l_um")}
    assert len(reqs) == 1 and reqs[0].params == s.values


URL_BAD = {
    "C_s-word": ("C_s", "abc"),
    "C_s-empty": ("C_s", ""),
    "C_s-nan": ("C_s", "nan"),
    "C_s-inf": ("C_s", "inf"),
    "C_s-overflow": ("C_s", "-1e400"),
    "z1-fraction": ("z1", "20.5"),
    "z1-word": ("z1", "twenty"),
    "z1-huge": ("z1", "1e300"),
    "A-word": ("A", "lots"),
    "A-negative": ("A", "-5"),
    "faults-not-json": ("faults", "not json"),
    "faults-object": ("faults", '{"kind":"broken","tooth":3}'),
    "faults-tooth-range": ("faults", '[{"kind":"broken","tooth":999}]'),
    "faults-kind": ("faults", '[{"kind":"melted","tooth":1}]'),
    "faults-key": ("faults", '[{"kind":"broken","tooth":1,"colour":"red"}]'),
    "faults-too-many": ("faults", "[" + ",".join(['{"kind":"broken","tooth":1}'] * 200) + "]"),
}


URL_KNOWN = {}


@pytest.mark.parametrize("name, text", [
    pytest.param(*v, id=k, marks=[known(URL_KNOWN[k])] if k in URL_KNOWN else [])
    for k, v in URL_BAD.items()])
def test_url_value_of_wrong_type_or_range_keeps_the_default(name, text):
    s, problems, reqs = apply({name: text, "e1_um": "12.5"})
    assert_clear(s.message, name)
    assert len(problems) == 1
    assert s.values[name] == DEFAULTS[name]
    assert s.values["e1_um"] == 12.5
    assert len(reqs) == 1


def test_url_unknown_name_is_ignored_with_a_message():
    s, problems, reqs = apply("bogus=1&C_s=80")
    assert_clear(s.message, "bogus")
    assert s.values == {**DEFAULTS, "C_s": 80.0}
    assert len(reqs) == 1


@pytest.mark.parametrize("query, fragment", [("scenario=sideways", "scenario"), ("x=furlongs", "x=")])
def test_url_unknown_choice_keeps_the_current_one(query, fragment):
    s, problems, reqs = apply(query)
    assert_clear(s.message, fragment)
    assert s.scenario == "steady" and s.x_unit == "ms"
    assert s.values == DEFAULTS
    assert len(reqs) == 1


@pytest.mark.parametrize("depth", [MEDIUM, DEEP])
def test_url_deeply_nested_faults_give_a_message(depth):
    s, problems, reqs = apply({"faults": nested_list(depth), "C_s": "70"})
    assert_clear(s.message, "faults")
    assert s.values == {**DEFAULTS, "C_s": 70.0}
    assert len(reqs) == 1


def test_url_very_long_value_gives_a_short_message():
    s, problems, reqs = apply({"C_s": "9" * 50_000})
    assert_clear(s.message, "C_s")
    assert s.values == DEFAULTS


def test_url_with_only_bad_values_still_shows_the_defaults():
    s, problems, reqs = apply("C_s=abc&z1=0&nonsense=1&scenario=none")
    assert len(problems) == 4
    assert s.values == DEFAULTS
    assert len(reqs) == 1 and reqs[0].scenario == "steady"


# ---------------------------------------------------------------------------
# Uploaded parameter files
# ---------------------------------------------------------------------------
@pytest.fixture
def edited():
    """A session whose user has changed C_s and chosen the full run."""
    s = DashboardState()
    assert s.set_params(C_s=123.0)
    s.scenario = "full"
    snapshot = (dict(s.values), s.scenario, len(s.requests), s.generation)
    return s, snapshot


def _too_large():
    return b'{"C_s": 10' + b" " * MAX_PARAMS_FILE_BYTES + b"}"


BAD_FILES = {
    "empty": b"",
    "malformed": b'{"C_s": 50,',
    "not an object": b"[1, 2, 3]",
    "not text": b"\xff\xfe\x00\x01\x89PNG",
    "too large": _too_large(),
    "deeply nested list": ('{"faults": ' + nested_list(DEEP) + "}").encode(),
    "deeply nested object": ('{"a": ' * DEEP + "1" + "}" * DEEP).encode(),
    "nested fault": ('{"faults": [' + nested_list(MEDIUM) + "]}").encode(),
    "nested tooth": ('{"faults": [{"kind": "broken", "tooth": ' + nested_list(MEDIUM) + "}]}").encode(),
    "unknown name": b'{"C_s": 50, "Cs": 60}',
    "out of range": b'{"l_um": 5000}',
    "wrong type": b'{"C_s": "fifty"}',
    "bool as integer": b'{"z1": true}',
    "NaN": b'{"C_s": NaN}',
    "overflow": b'{"C_s": 1e400}',
    "too many faults": json.dumps({"faults": [{"kind": "broken", "tooth": 1}] * 1000}).encode(),
    "long string": json.dumps({"C_s": "x" * 500_000}).encode(),
    "impossible combination": b'{"a_k": 0.5, "b_k": 0.3}',
}


FILE_KNOWN = {}


def file_cases(cases):
    return [pytest.param(k, id=k, marks=[known(FILE_KNOWN[k])] if k in FILE_KNOWN else [])
            for k in cases]


@pytest.mark.parametrize("kind", file_cases(BAD_FILES))
def test_uploaded_bad_file_changes_nothing(edited, kind):
    s, (values, scenario, n_requests, generation) = edited
    ok = s.load_json(BAD_FILES[kind], "class.json")
    assert ok is False
    assert s.message_kind == "warning"
    assert_clear(s.message, "class.json")
    assert s.values == values
    assert s.scenario == scenario
    assert len(s.requests) == n_requests and s.generation == generation


def test_uploaded_file_at_the_size_limit_is_accepted(edited):
    s, (values, scenario, n_requests, generation) = edited
    body = b'{"C_s": 77.0}'
    data = body[:-1] + b" " * (MAX_PARAMS_FILE_BYTES - len(body)) + b"}"
    assert len(data) == MAX_PARAMS_FILE_BYTES
    assert s.load_json(data, "big.json") is True
    assert s.values["C_s"] == 77.0
    assert len(s.requests) == n_requests + 1


def test_uploaded_file_one_byte_over_the_limit_is_refused(edited):
    s, (values, *_rest) = edited
    body = b'{"C_s": 77.0}'
    data = body[:-1] + b" " * (MAX_PARAMS_FILE_BYTES + 1 - len(body)) + b"}"
    assert s.load_json(data, "big.json") is False
    assert_clear(s.message, "big.json", str(MAX_PARAMS_FILE_BYTES))
    assert s.values == values


def test_a_good_file_after_a_bad_one_loads(edited):
    s, (values, *_rest) = edited
    assert s.load_json(BAD_FILES["malformed"], "bad.json") is False
    assert s.load_json(b'{"C_s": 321.0}', "good.json") is True
    assert s.values["C_s"] == 321.0


# ---------------------------------------------------------------------------
# Command-line files
# ---------------------------------------------------------------------------
CLI_BAD = BAD_FILES


def run_cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = cli_main([str(a) for a in argv], out=out, err=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("kind", file_cases(CLI_BAD))
def test_cli_bad_params_file_exits_2_and_writes_nothing(tmp_path, kind):
    path = tmp_path / "params.json"
    path.write_bytes(CLI_BAD[kind])
    out_file = tmp_path / "run.npz"
    kept = tmp_path / "kept.csv"
    kept.write_text("an earlier run\n")
    for target in (out_file, kept):
        code, out, err = run_cli("simulate", "--params", path, "--out", target)
        assert code == 2, (code, err[:300])
        assert out == ""
        assert err.count("\n") == 1 and err.endswith("\n"), err[:300]
        assert_clear(err)
    assert not out_file.exists()
    assert kept.read_text() == "an earlier run\n"


@pytest.mark.parametrize("make", ["missing", "directory"])
def test_cli_params_path_that_is_no_file_exits_2(tmp_path, make):
    path = tmp_path / "params.json"
    if make == "directory":
        path.mkdir()
    code, out, err = run_cli("modes", "--params", path)
    assert code == 2 and out == ""
    assert_clear(err, "params.json")


# ---------------------------------------------------------------------------
# Random parameter dictionaries through validation and simulate
# ---------------------------------------------------------------------------
#: Wall-time limit given to simulate. [s]
LIMIT = 1.0
#: Allowed beyond it: process start-up is excluded; this covers the last chunk
#: of integration, the output arrays and passing the answer back. [s]
GRACE = 2.0
#: Random dictionaries per run (raise it locally for a longer search).
EXAMPLES = int(os.environ.get("GEARCORE_HYPOTHESIS_EXAMPLES", "50"))
NAMES = GearboxParams.names()
SCALARS = [n for n in NAMES if n not in ("A", "faults")]


def _number_strategies(name):
    """(valid, any) strategies for a scalar parameter: in range, or anything at all."""
    par = GearboxParams.param[name]
    lo, hi = par.bounds
    integer = isinstance(par, gearcore.model.params.Count)
    if integer:
        valid = st.integers(lo, hi)
        beyond = st.one_of(st.integers(hi + 1, hi + 10**6), st.integers(lo - 10**6, lo - 1))
    elif (par.metadata or {}).get("log") and lo > 0:
        valid = st.floats(math.log10(lo), math.log10(hi)).map(lambda e: min(max(10.0 ** e, lo), hi))
        beyond = st.sampled_from([lo / 10, hi * 10, -lo])
    else:
        valid = st.floats(lo, hi, allow_nan=False)
        beyond = st.sampled_from([lo - 1.0, hi + 1.0, hi * 1e6 + 1.0])
    wrong = st.sampled_from([float("nan"), float("inf"), -float("inf"), "1", None, True, [1.0], {}])
    return valid, st.one_of(valid, valid, beyond, wrong)


def _fault_strategies():
    unit = st.floats(0.0, 1.0)

    def faults(tooth):
        return st.one_of(
            st.fixed_dictionaries({"kind": st.just("broken"), "tooth": tooth}),
            st.fixed_dictionaries({"kind": st.just("stiffness"), "tooth": tooth, "factor": unit}),
            st.fixed_dictionaries({"kind": st.just("pitting"), "tooth": tooth,
                                   "depth_um": st.floats(0.0, 200.0), "start": unit, "end": unit}),
        )

    bad = st.sampled_from([{"kind": "melted", "tooth": 1}, {"tooth": 1}, 3, "broken",
                           {"kind": "broken", "tooth": 1, "x": 1}, {"kind": "broken", "tooth": 1.5},
                           {"kind": "broken", "tooth": -1}, {"kind": "broken", "tooth": 500}])
    valid = st.lists(faults(st.integers(0, 7)), max_size=3)
    return valid, st.lists(st.one_of(faults(st.integers(0, 7)), bad), max_size=4)


VALID, ANY = {}, {}
for _n in NAMES:
    if _n == "A":
        VALID[_n] = st.one_of(st.just("auto"), st.floats(0.0, 1e5))
        ANY[_n] = st.one_of(VALID[_n], st.sampled_from([-1.0, "AUTO", None, float("nan")]))
    elif _n == "faults":
        VALID[_n], ANY[_n] = _fault_strategies()
    else:
        VALID[_n], ANY[_n] = _number_strategies(_n)
UNKNOWN = st.sampled_from(["Cs", "seed ", "", "__class__", "z3"])


def _dicts(values, max_size):
    return st.lists(st.sampled_from(NAMES), unique=True, max_size=max_size).flatmap(
        lambda names: st.fixed_dictionaries({n: values[n] for n in names}))


#: Half in range (they mostly reach simulate), half anything, some with an unknown name.
param_dicts = st.one_of(
    _dicts(VALID, 5),
    _dicts(ANY, 6),
    st.tuples(_dicts(ANY, 3), UNKNOWN).map(lambda t: {**t[0], t[1]: 1.0}),
)


def _solve_and_check(values, scenario, max_seconds):
    """In the watchdog process: validate, simulate, and check the outputs there.

    Returns ("value_error", msg), ("simulation_error", reason) or ("ok", problems, n).
    """
    import numpy as np

    try:
        p = gearcore.GearboxParams.from_dict(values)
    except ValueError as exc:
        return ("value_error", str(exc))
    try:
        r = gearcore.simulate(p, scenario=scenario, max_seconds=max_seconds)
    except ValueError as exc:
        return ("value_error", str(exc))
    except gearcore.SimulationError as exc:
        return ("simulation_error", exc.reason)
    problems = []
    for name in ("t", "Kd", "Da", "Dv", "F", "M1", "M_h"):
        bad = int(np.count_nonzero(~np.isfinite(r[name])))
        if bad:
            problems.append(f"{name}: {bad} non-finite of {len(r)}")
    # Kd1 and Ad divide by the input moment M1 + M_h: NaN is allowed only where it
    # vanishes (at rest), i.e. is a tiny fraction of the nominal pinion moment.
    at_rest = np.abs(r.M1 + r.M_h) <= 1e-3 * r.meta["M_rN"] / r.meta["u"]
    for name in ("Kd1", "Ad"):
        nonfinite = ~np.isfinite(r[name])
        if np.any(nonfinite & ~at_rest):
            problems.append(f"{name}: {int(np.count_nonzero(nonfinite & ~at_rest))} non-finite "
                            "samples where the input moment is not zero")
        if np.any(np.isinf(r[name])):
            problems.append(f"{name}: infinite values")
    if len(r) == 0:
        problems.append("no samples")
    return ("ok", problems, len(r))


class Watchdog:
    """One spawned worker that runs `_solve_and_check`; killed and replaced if late."""

    def __init__(self):
        self.ctx = multiprocessing.get_context("spawn")
        self.pool = None

    def _ensure(self):
        if self.pool is None:
            self.pool = ProcessPoolExecutor(max_workers=1, mp_context=self.ctx)
            self.pool.submit(_solve_and_check, {}, "steady", 60.0).result(timeout=300)  # warm

    def run(self, values, scenario, max_seconds, timeout):
        self._ensure()
        t0 = time.perf_counter()
        fut = self.pool.submit(_solve_and_check, values, scenario, max_seconds)
        try:
            answer = fut.result(timeout=timeout)
        except FutureTimeout:
            self.kill()
            return ("hung", time.perf_counter() - t0)
        return answer + (time.perf_counter() - t0,)

    def kill(self):
        if self.pool is not None:
            for proc in list(getattr(self.pool, "_processes", {}).values()):
                proc.kill()
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


@pytest.fixture(scope="module")
def watchdog():
    w = Watchdog()
    yield w
    w.kill()


def check_answer(answer, limit):
    kind, *rest = answer
    elapsed = rest[-1]
    assert kind != "hung", f"no answer {elapsed:.1f} s after asking with max_seconds={limit}"
    assert elapsed <= limit + GRACE, f"answered after {elapsed:.1f} s with max_seconds={limit}"
    if kind == "value_error":
        msg = rest[0]
        assert_clear(msg)
        assert "Parameter" in msg or "parameter" in msg or "params" in msg, msg
    elif kind == "simulation_error":
        assert rest[0] in ("non-finite state", "step budget", "step too small", "wall time"), rest
    else:
        assert kind == "ok", answer
        assert rest[0] == [], rest[0]


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
          phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target])
@given(values=param_dicts, scenario=st.sampled_from(["steady", "full"]))
# found by an earlier search: a slow synchronous speed with a low rated speed put the
# operating slip above 1 (a negative mesh period) and the sample grid came out empty
@example(values={"load_factor": 1.956933819280975, "I_m": 1.0, "n_sync_rpm": 5446.342025826417},
         scenario="full")
def test_random_parameters_give_a_clear_error_or_finite_outputs_in_time(watchdog, values, scenario):
    note(f"values={values!r}, scenario={scenario!r}")
    answer = watchdog.run(values, scenario, LIMIT, timeout=LIMIT + GRACE)
    note(f"answer={answer[:2]!r}")
    event(f"{scenario}: {answer[0]}" + (f" ({answer[1]})" if answer[0] == "simulation_error" else ""))
    target(float(answer[-1]), label="seconds to answer")  # steer towards slow solves
    check_answer(answer, LIMIT)


@pytest.mark.slow
def test_a_stiff_light_mesh_stops_near_its_time_limit(watchdog):
    # Tiny pinion inertia with the stiffest mesh: a natural period of a few ns, so
    # millions of steps per output sample chunk.  The solve must still stop near
    # max_seconds (here it may stop with "wall time" or "step budget").
    values = {"I_1p": 1e-6, "C": 1e11}
    check_answer(watchdog.run(values, "steady", 0.5, timeout=0.5 + GRACE), 0.5)


# ---------------------------------------------------------------------------
# A run's cost, estimated before it starts (issue 16, item 4)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("changes", [{}, {"C": 1e11}, {"I_1p": 1e-4, "I_2p": 1e-4},
                                     {"I_1p": 3e-5, "I_2p": 3e-5}])
def test_the_step_estimate_is_within_a_factor_two_of_the_solver_s_count(changes):
    """Against the integrator's own count of steps taken (accepted + rejected)."""
    p = GearboxParams(**changes)
    r = gearcore.simulate(p, "steady", max_seconds=60)
    taken = r.meta["solver"]["accepted_steps"] + r.meta["solver"]["rejected_steps"]
    est, _ = estimate_steps(p.to_dict(), "steady")
    assert 0.5 < est / taken < 2.0, (changes, est, taken)


def test_every_preset_is_within_the_dashboard_s_step_budget():
    for name in gearcore.PRESETS:
        for scenario in STEP_BUDGET:
            assert cost_message(gearcore.preset(name).to_dict(), scenario) == "", (name, scenario)
