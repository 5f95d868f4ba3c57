"""The ``gearcore`` command line: outputs, files, exit codes and error lines.

Most cases drive ``gearcore.cli.main`` in-process; a few run the installed
console script to check what a user sees.  Runs are kept short (a few mesh
periods) so the whole file takes seconds.
"""

import io
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore.cli import main
from gearcore.model.result import SIGNALS, SUMMARY_SIGNALS

SHORT = ["--set", "settle_mesh=2", "--set", "show_mesh=3", "--set", "samples_per_mesh=32"]
SHORT_PARAMS = {"settle_mesh": 2, "show_mesh": 3, "samples_per_mesh": 32}
FULL_SHORT = ["--scenario", "full", "--set", "t_runup=0.05", "--set", "t_free=0.02",
              "--set", "t_ramp=0.02", "--set", "t_const=0.02", "--set", "samples_per_mesh=16"]


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def bad(*argv, parts=()):
    """Exit code 2, nothing on stdout, one line on stderr holding every fragment."""
    code, out, err = run(*argv)
    assert code == 2, (code, out, err)
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert err.startswith("gearcore: error: ")
    for part in parts:
        assert part in err, f"{part!r} not in {err!r}"
    return err


GEARCORE = shutil.which("gearcore")
needs_script = pytest.mark.skipif(GEARCORE is None, reason="console script not installed")


def script(*argv):
    return subprocess.run([GEARCORE, *argv], capture_output=True, text=True, timeout=120)


# ---------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------
def test_cli_simulate_summary():
    code, out, err = run("simulate", *SHORT, "--summary")
    assert code == 0 and err == ""
    doc = json.loads(out)  # one JSON object, nothing else
    assert set(doc) == {"meta", "periods"}
    assert doc["meta"]["scenario"] == "steady"
    assert_allclose(doc["meta"]["n_op_rpm"], 980.0)
    assert list(doc["periods"]) == ["4"]
    for name in SUMMARY_SIGNALS:
        s = doc["periods"]["4"][name]
        assert set(s) == {"min", "max", "rms"}
        assert s["min"] <= s["max"]
        assert s["rms"] >= 0
    # checked independently against the library on the same parameters
    r = gearcore.simulate(scenario="steady", **SHORT_PARAMS)
    assert_allclose(doc["periods"]["4"]["Kd"]["max"], float(np.max(r.Kd)), rtol=1e-12)
    assert_allclose(doc["periods"]["4"]["Da"]["min"], float(np.min(r.Da)), rtol=1e-12)
    assert_allclose(doc["periods"]["4"]["Dv"]["rms"], float(np.sqrt(np.mean(r.Dv ** 2))),
                    rtol=1e-12)


def test_cli_simulate_without_out_prints_summary():
    code, out, err = run("simulate", *SHORT)
    assert code == 0
    assert set(json.loads(out)) == {"meta", "periods"}


def test_cli_simulate_full_summary_has_four_periods_and_skips_nan():
    code, out, err = run("simulate", *FULL_SHORT, "--summary")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["meta"]["scenario"] == "full"
    assert list(doc["periods"]) == ["1", "2", "3", "4"]
    # Kd1 and Ad are NaN at rest (t = 0); the summary skips NaN, so values stay finite
    for per in doc["periods"].values():
        for name in SUMMARY_SIGNALS:
            for v in per[name].values():
                assert v is None or np.isfinite(v)
    r = gearcore.simulate(scenario="full", t_runup=0.05, t_free=0.02, t_ramp=0.02, t_const=0.02,
                          samples_per_mesh=16)
    assert np.isnan(r.Kd1[0]) and np.isnan(r.Ad[0])
    sel = r.period == 1
    assert_allclose(doc["periods"]["1"]["Kd1"]["max"], np.nanmax(r.Kd1[sel]), rtol=1e-12)


def test_cli_simulate_out_npz(tmp_path):
    path = tmp_path / "run.npz"
    code, out, err = run("simulate", *SHORT, "--out", str(path))
    assert code == 0, err
    assert str(path) in out and "96 samples" in out  # 3 mesh periods x 32 samples
    with np.load(path, allow_pickle=False) as data:
        assert set(data.files) == set(SIGNALS) | {"meta"}
        for name in SIGNALS:
            assert data[name].shape == (96,), name
        meta = json.loads(str(data["meta"]))
        assert meta["scenario"] == "steady"
        assert meta["params"]["show_mesh"] == 3
        assert gearcore.GearboxParams.from_dict(meta["params"]) == gearcore.GearboxParams(
            **SHORT_PARAMS)
        assert np.all(data["period"] == 4)
        r = gearcore.simulate(**SHORT_PARAMS)
        assert_allclose(data["Kd"], r.Kd, rtol=1e-12)


def test_cli_simulate_out_npz_and_summary(tmp_path):
    path = tmp_path / "run.npz"
    code, out, err = run("simulate", *SHORT, "--out", str(path), "--summary")
    assert code == 0 and path.exists()
    assert set(json.loads(out)) == {"meta", "periods"}


def test_cli_simulate_out_csv(tmp_path):
    path = tmp_path / "run.CSV"  # the suffix check ignores case
    code, out, err = run("simulate", *SHORT, "--out", str(path))
    assert code == 0, err
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# t [s]")
    assert lines[1].split(",") == list(SIGNALS)
    table = np.loadtxt(path, delimiter=",", skiprows=2)
    assert table.shape == (96, len(SIGNALS))
    named = np.genfromtxt(path, delimiter=",", skip_header=1, names=True)
    r = gearcore.simulate(**SHORT_PARAMS)
    assert_allclose(named["Kd"], r.Kd, rtol=1e-15)
    assert_allclose(named["t"], r.t, rtol=1e-15)
    assert np.array_equal(named["tooth"], r.tooth)


def test_cli_simulate_preset_chaari2012():
    code, out, err = run("simulate", "--preset", "chaari2012", *SHORT, "--summary")
    assert code == 0, err
    meta = json.loads(out)["meta"]
    assert_allclose(meta["n_op_rpm"], 1470.0, rtol=1e-9)
    assert meta["scenario"] == "steady"  # the preset's scenario
    p = gearcore.preset("chaari2012", **SHORT_PARAMS)
    assert_allclose(meta["F_nom"], gearcore.simulate(p).meta["F_nom"])


def test_cli_simulate_params_file(tmp_path):
    path = tmp_path / "p.json"
    gearcore.GearboxParams(e1_um=-5.0, r=0.3, seed=4, **SHORT_PARAMS).to_json(path)
    code, out, err = run("simulate", "--params", str(path), "--summary")
    assert code == 0, err
    meta = json.loads(out)["meta"]
    expected = gearcore.simulate(e1_um=-5.0, r=0.3, seed=4, **SHORT_PARAMS)
    assert_allclose(meta["tooth_errors_um"], expected.meta["tooth_errors_um"])
    assert_allclose(json.loads(out)["periods"]["4"]["Kd"]["max"], np.max(expected.Kd),
                    rtol=1e-12)


def test_cli_set_order_preset_then_params_then_set(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"k1": 3e5, "z2": 61}))
    args = ["--preset", "default", "--params", str(path), "--set", "z2=62", "--set", "z2=63",
            "--set", "faults=[{\"kind\": \"broken\", \"tooth\": 3}]", "--set", "A=5",
            "--json"]
    code, out, err = run("modes", *args)
    assert code == 0, err
    m = gearcore.modes(gearcore.GearboxParams(k1=3e5, z2=63, A=5.0,
                                              faults=[{"kind": "broken", "tooth": 3}]))
    assert_allclose(json.loads(out)["frequencies_hz"], m.frequencies_hz, rtol=1e-12)


def test_cli_set_repeated_in_simulate():
    code, out, err = run("simulate", *SHORT, "--set", "e1_um=3", "--set", "e1_um=-4",
                         "--set", "r=0.5", "--set", "seed=9", "--set", "A=auto")
    assert code == 0, err
    errs = json.loads(out)["meta"]["tooth_errors_um"]
    assert_allclose(errs, gearcore.model.mesh.tooth_errors(-4.0, 0.5, 9, 20) * 1e6)


# ---------------------------------------------------------------------------
# modes, presets
# ---------------------------------------------------------------------------
def test_cli_modes_json():
    code, out, err = run("modes", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert_allclose(doc["frequencies_hz"], [0.0, 79.0, 212.0, 2334.0], rtol=2e-3, atol=1e-3)
    assert doc["mesh_mode"] == 3
    assert_allclose(doc["f_mesh"], 326.7, atol=0.05)
    assert_allclose(doc["N"], doc["f_mesh"] / doc["f_n"])
    assert_allclose(doc["T_n"], 1 / doc["f_n"])
    assert_allclose(doc["C_m"], 1.68e9)


def test_cli_modes_text():
    code, out, err = run("modes", "--preset", "chaari2012")
    assert code == 0
    assert "<- mesh mode" in out and "resonance ratio N" in out


def test_cli_presets_json():
    code, out, err = run("presets", "--json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == set(gearcore.PRESETS)
    assert doc["chaari2012"]["params"]["z2"] == 40
    assert doc["default"]["params"] == {}
    assert all(v["doc"] and v["scenario"] in ("steady", "full") for v in doc.values())


def test_cli_presets_text():
    code, out, err = run("presets")
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == list(gearcore.PRESETS)


# ---------------------------------------------------------------------------
# Bad input: exit code 2, one line on stderr
# ---------------------------------------------------------------------------
def test_cli_bad_unknown_name():
    bad("simulate", "--set", "bogus=1", parts=["'bogus'", "known parameters: z1"])
    bad("modes", "--set", "z_1=20", parts=["'z_1'", "did you mean 'z1'"])


@pytest.mark.parametrize("item, parts", [
    ("k1=-5", ["'k1'", "out of range", "100 <= k1 <= 1e+09"]),
    ("z1=7", ["'z1'", "8 <= z1 <= 150"]),
    ("a_e=1", ["'a_e'", "0 < a_e < 1"]),
    ("mu=nan", ["'mu'", "finite", "0 <= mu <= 0.3"]),
    ("load_factor=2.5", ["'load_factor'", "load_factor < breakdown_ratio"]),
    ("a_k=0.5", ["a_k <= b_k <= c_k"]),
    ("A=-1", ["'A'", '"auto"']),
    ("faults=[{\"kind\": \"broken\", \"tooth\": 30}]", ["'faults[0].tooth'", "0 <= tooth <= 19"]),
    ("faults=[{\"kind\": \"cracked\", \"tooth\": 3}]", ["'faults[0].kind'", "'stiffness'"]),
])
def test_cli_bad_out_of_range(item, parts):
    bad("simulate", "--set", item, parts=parts)
    bad("modes", "--set", item, parts=parts)


@pytest.mark.parametrize("item, parts", [
    ("z1=20.5", ["'z1'", "integer", "'20.5'"]),
    ("z1=abc", ["'z1'", "integer"]),
    ("k1=abc", ["'k1'", "number"]),
    ("A=big", ["'A'"]),
    ("faults=notjson", ["'faults'", "JSON list"]),
    ("k1", ["--set", "NAME=VALUE"]),
])
def test_cli_bad_wrong_type(item, parts):
    bad("simulate", "--set", item, parts=parts)


def test_cli_bad_wrong_type_names_range():
    bad("simulate", "--set", "z1=20.5", parts=["8 <= z1 <= 150"])


def test_cli_bad_malformed_json_file(tmp_path):
    path = tmp_path / "p.json"
    path.write_text('{"k1": 3e5,,}')
    bad("simulate", "--params", str(path), parts=["not valid JSON", "line 1, column 12"])
    path.write_text("[1, 2]")
    bad("simulate", "--params", str(path), parts=["JSON object"])
    path.write_text('{"k1": "big"}')
    bad("simulate", "--params", str(path), parts=["'k1'", "number"])
    path.write_text('{"kone": 1}')
    bad("modes", "--params", str(path), parts=["'kone'"])


def test_cli_bad_malformed_json_file_named(tmp_path):
    path = tmp_path / "p.json"
    path.write_text("{bad")
    bad("simulate", "--params", str(path), parts=[str(path)])


def test_cli_bad_missing_file(tmp_path):
    path = tmp_path / "missing.json"
    bad("simulate", "--params", str(path), parts=[str(path), "cannot be read"])


def test_cli_bad_unknown_preset():
    bad("simulate", "--preset", "nope", parts=["'nope'", "default", "chaari2012"])
    bad("modes", "--preset", "nope", parts=["'nope'", "chaari2012"])


@pytest.mark.parametrize("name", ["run.txt", "run", "run.npz.bak", "run.json"])
def test_cli_bad_out_suffix(name, tmp_path):
    bad("simulate", *SHORT, "--out", str(tmp_path / name), parts=["--out", ".npz", ".csv"])
    assert not (tmp_path / name).exists()


def test_cli_bad_out_unwritable(tmp_path):
    bad("simulate", *SHORT, "--out", str(tmp_path / "no" / "dir" / "run.npz"),
        parts=["--out", "cannot be written"])


@pytest.mark.parametrize("argv, parts", [
    (["frobnicate"], ["invalid choice", "'frobnicate'", "simulate", "modes", "presets"]),
    ([], ["command"]),
    (["simulate", "--scenario", "bogus"], ["--scenario", "'bogus'", "steady", "full"]),
    (["simulate", "--bogus-flag"], ["unrecognized arguments", "--bogus-flag"]),
    (["simulate", "--max-seconds", "abc"], ["--max-seconds", "'abc'"]),
    (["simulate", "--max-seconds", "0"], ["--max-seconds", "positive"]),
    (["presets", "--set", "k1=1"], ["unrecognized arguments"]),
])
def test_cli_bad_arguments(argv, parts):
    bad(*argv, parts=parts)


# ---------------------------------------------------------------------------
# Solver failure: exit code 3
# ---------------------------------------------------------------------------
def test_cli_solver_failure_wall_time():
    code, out, err = run("simulate", "--max-seconds", "0.001", "--scenario", "full")
    assert code == 3
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("gearcore: solver failure:")
    assert "wall time" in err and "0.001 s" in err


# ---------------------------------------------------------------------------
# The installed console script
# ---------------------------------------------------------------------------
@needs_script
def test_script_presets_json():
    proc = script("presets", "--json")
    assert proc.returncode == 0, proc.stderr
    assert set(json.loads(proc.stdout)) == set(gearcore.PRESETS)


@needs_script
def test_script_simulate_summary():
    proc = script("simulate", *SHORT, "--summary")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    r = gearcore.simulate(**SHORT_PARAMS)
    assert_allclose(doc["periods"]["4"]["Kd"]["max"], np.max(r.Kd), rtol=1e-12)


@needs_script
@pytest.mark.parametrize("argv, part", [
    (["simulate", "--set", "k1=-5"], "'k1'"),
    (["simulate", "--set", "z1=20.5"], "'z1'"),
    (["frobnicate"], "invalid choice"),
])
def test_script_bad_input(argv, part):
    proc = script(*argv)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and part in proc.stderr
    assert "Traceback" not in proc.stderr


@needs_script
def test_script_solver_failure():
    proc = script("simulate", "--max-seconds", "0.001", "--scenario", "full")
    assert proc.returncode == 3
    assert "wall time" in proc.stderr and "Traceback" not in proc.stderr


def test_module_entry_point():
    proc = subprocess.run([sys.executable, "-m", "gearcore", "simulate", "--set", "g=2"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "'g'" in proc.stderr and "Traceback" not in proc.stderr


def test_cli_help_goes_to_out():
    code, out, err = run("--help")
    assert code == 0
    assert "simulate" in out


# ---------------------------------------------------------------------------
# Hostile input (issue 16): exit 2 with one line naming what is at fault, never a
# traceback, never a hang, and nothing run before the options are checked
# ---------------------------------------------------------------------------
DEEP = "[" * 30_000 + "]" * 30_000
#: A full run of 1.2e9 samples: 40 s at a mesh frequency of 15 kHz, 2048 samples a period.
HUGE_FULL = ["--scenario", "full", "--set", "z1=150", "--set", "n_sync_rpm=6000",
             "--set", "n_rated_rpm=5900", "--set", "samples_per_mesh=2048",
             "--set", "t_runup=10", "--set", "t_free=10", "--set", "t_ramp=10", "--set", "t_const=10"]


def sweep_args(tmp_path, *extra):
    return ["sweep", "--grid", "e1_um=1", "--quiet", "--workers", "0", "--no-indicators",
            *SHORT, "--out", str(tmp_path / "s.parquet"), *extra]


def spec_file(tmp_path, spec, name="spec.json"):
    path = tmp_path / name
    path.write_text(spec if isinstance(spec, str) else json.dumps(spec))
    return str(path)


def test_cli_deeply_nested_faults_in_set_exit_2():
    bad("simulate", "--set", "faults=" + DEEP, parts=["'faults'", "nested too deeply"])


def test_cli_run_over_the_sample_cap_exit_2_before_allocating():
    from gearcore.model.simulate import MAX_SAMPLES

    err = bad("simulate", *HUGE_FULL, parts=["1,208,320,001 samples", "samples_per_mesh",
                                              f"{MAX_SAMPLES:,}"])
    assert "t_const" in err
    with pytest.raises(ValueError, match="samples"):  # the cap is simulate's own
        gearcore.simulate(scenario="steady", show_mesh=5000, samples_per_mesh=2048)


def test_cli_integer_of_5000_digits_in_a_file_names_the_parameter(tmp_path):
    path = spec_file(tmp_path, '{"z1": ' + "9" * 5000 + "}", "p.json")
    bad("simulate", "--params", path, parts=["Parameter 'z1'", "4300 digits", "8 <= z1 <= 150"])
    bad("simulate", "--set", "z1=" + "9" * 5000, parts=["Parameter 'z1'", "8 <= z1 <= 150"])


@pytest.mark.parametrize("extra, parts", [
    (["--snr-db", "nan"], ["--snr-db", "nan", "finite"]),
    (["--snr-db", "inf"], ["--snr-db", "finite"]),
    (["--revolutions", "0"], ["--revolutions", "1 to"]),
    (["--grid", "C_s=nan"], ["'C_s'", "finite", "0 <= C_s"]),
    (["--grid", "e1_um=0:10:1000000000"], ["--grid e1_um", "COUNT from 1 to 1,000,000"]),
    (["--seeds", "1000000000"], ["--seeds", "1,000,000"]),
    (["--workers", "-3"], ["--workers", "0 to 1024"]),
])
def test_cli_sweep_options_checked_before_any_run(tmp_path, extra, parts):
    bad(*sweep_args(tmp_path, *extra), parts=parts)
    assert not (tmp_path / "s.parquet").exists() and not (tmp_path / "s.parquet.parts").exists()


def test_cli_sweep_grid_times_seeds_over_the_cap_exit_2(tmp_path):
    bad("sweep", "--grid", "e1_um=0:10:1000", "--grid", "C_s=0:10:1000", "--seeds", "2",
        "--quiet", "--out", str(tmp_path / "s.parquet"), parts=["2,000,000 runs", "1,000,000"])


@pytest.mark.parametrize("where", ["file-as-folder", "proc"])
def test_cli_sweep_unwritable_out_exit_2_before_any_run(tmp_path, where):
    (tmp_path / "f").write_text("x")
    out = str(tmp_path / "f" / "s.parquet") if where == "file-as-folder" else "/proc/s.parquet"
    code, stdout, err = run("sweep", "--grid", "e1_um=1", "--quiet", "--workers", "0", *SHORT,
                            "--out", out)
    assert code == 2 and err.count("\n") == 1 and "--out" in err, err


def test_cli_sweep_unreachable_dask_exit_2(tmp_path):
    pytest.importorskip("distributed")
    err = bad(*sweep_args(tmp_path, "--dask", "tcp://127.0.0.1:9"),
              parts=["--dask", "tcp://127.0.0.1:9", "no Dask scheduler"])
    assert "Parameter" not in err


@pytest.mark.parametrize("spec, parts", [
    ({"operating": [1]}, ["'operating'", "JSON object"]),
    ({"stiffness": "x"}, ["'stiffness'", "JSON object"]),
    ({"pitting": 3}, ["'pitting'", "JSON object"]),
    ({"noise": 3}, ["'noise'", "JSON object"]),
    ({"faults": ["broken"]}, ["'faults'", "JSON object"]),
    ({"examples": 1, "samples_per_rev": 10**12}, ["'samples_per_rev'", "16 to 65536"]),
    ({"examples": 10**12}, ["'examples'", "1 to 1,000,000"]),
    ({"revolutions": 10**9}, ["'revolutions'", "1 to 1000"]),
    ({"operating": {"load_factor": {"uniform": [[[[[[[[[[1]]]]]]]]]]}}}, ["nested too deeply"]),
    ('{"operating": ' + DEEP + "}", ["nested too deeply"]),
])
def test_cli_dataset_bad_spec_exit_2(tmp_path, spec, parts):
    bad("dataset", "--spec", spec_file(tmp_path, spec), "--out", str(tmp_path / "d"), "--quiet",
        parts=parts)
    assert not (tmp_path / "d").exists()


def test_cli_dataset_spec_size_is_limited(tmp_path):
    from gearcore.studies.dataset import MAX_SPEC_BYTES

    big = '{"examples": 1, "base": "default"' + " " * MAX_SPEC_BYTES + "}"
    bad("dataset", "--spec", spec_file(tmp_path, big), "--out", str(tmp_path / "d"),
        parts=["Spec file", f"at most {MAX_SPEC_BYTES} bytes"])


def test_cli_dataset_out_on_an_existing_file_exit_2(tmp_path):
    (tmp_path / "taken").write_text("keep me")
    bad("dataset", "--spec", spec_file(tmp_path, {"examples": 1}), "--out",
        str(tmp_path / "taken"), parts=["--out", "is a file", "folder"])
    assert (tmp_path / "taken").read_text() == "keep me"


@pytest.fixture()
def fifo(tmp_path):
    import os

    path = tmp_path / "fifo"
    os.mkfifo(path)
    return str(path)


@pytest.mark.parametrize("source", ["/dev/zero", "/dev/urandom", "fifo"])
@pytest.mark.parametrize("command", ["simulate --params", "dataset --spec"])
def test_cli_devices_and_fifos_are_refused_at_once(command, source, fifo, tmp_path):
    """A device reports size 0 and never ends; a FIFO blocks its reader: both are refused from
    the file's type, before it is opened (run as a process: on failure it would hang)."""
    path = fifo if source == "fifo" else source
    argv = [sys.executable, "-m", "gearcore.cli", *command.split(), path]
    if command.startswith("dataset"):
        argv += ["--out", str(tmp_path / "d")]
    try:
        r = subprocess.run(argv, capture_output=True, text=True, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{command} {source} did not return within 30 s")
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert path in r.stderr and ("device" in r.stderr or "FIFO" in r.stderr)


# -- the property: every subcommand, generated bad arguments -------------------
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

_FLOAT_BAD = st.sampled_from(["nan", "inf", "-inf", "NaN", "1e999"])
_WORD = st.text(alphabet="abcdfghjklmopqrsuvwxyz_<>&;'\"{}[]() \\\t", min_size=1, max_size=12)
_HUGE_INT = st.integers(min_value=10**7, max_value=10**30).map(str)
_NEG_INT = st.integers(max_value=-1).map(str)
_DIGITS = st.integers(min_value=4301, max_value=6000).map(lambda n: "9" * n)
_NUMERIC = [n for n in gearcore.GearboxParams.names() if n not in ("A", "faults")]


def _bad_set():
    """--set NAME=VALUE that no parameter accepts."""
    name = st.sampled_from(_NUMERIC)
    value = st.one_of(_FLOAT_BAD, _WORD.filter(lambda w: w.strip() != "auto"), _DIGITS,
                      st.just("1e308"), st.just("-1e308"))
    unknown = st.text(alphabet="qxz_", min_size=1, max_size=8).map(lambda n: f"{n}=1")
    faults = st.one_of(st.integers(1, 3000).map(lambda d: "faults=" + "[" * d + "]" * d),
                       _WORD.map(lambda w: "faults=" + w),
                       st.just('faults=[{"kind": "broken", "tooth": 1e999}]'),
                       st.just('faults=[{"kind": "cracked"}]'))
    return st.one_of(st.tuples(name, value).map(lambda t: f"{t[0]}={t[1]}"), unknown, faults)


def _bad_option(command):
    """(option, value) pairs of `command` that are bad, each a list of argv items."""
    setarg = _bad_set().map(lambda v: ["--set", v])
    common = {
        "simulate": [setarg, _FLOAT_BAD.map(lambda v: ["--max-seconds", v]),
                     st.sampled_from(["0", "-1"]).map(lambda v: ["--max-seconds", v]),
                     _WORD.map(lambda v: ["--scenario", v]), _WORD.map(lambda v: ["--preset", v])],
        "modes": [setarg, _WORD.map(lambda v: ["--preset", v])],
        "diagnose": [setarg, _FLOAT_BAD.map(lambda v: ["--snr-db", v]),
                     st.one_of(_NEG_INT, _HUGE_INT, st.just("0")).map(lambda v: ["--revolutions", v]),
                     _NEG_INT.map(lambda v: ["--seed", v]), _WORD.map(lambda v: ["--shaft", v])],
        "sweep": [setarg, _FLOAT_BAD.map(lambda v: ["--snr-db", v]),
                  st.one_of(_NEG_INT, _HUGE_INT, st.just("0")).map(lambda v: ["--seeds", v]),
                  st.one_of(_NEG_INT, _HUGE_INT, st.just("0")).map(lambda v: ["--revolutions", v]),
                  _bad_set().map(lambda v: ["--grid", v]),
                  st.tuples(st.sampled_from(_NUMERIC), _FLOAT_BAD).map(
                      lambda t: ["--grid", f"{t[0]}=0:{t[1]}:3"]),
                  _HUGE_INT.map(lambda n: ["--grid", f"e1_um=0:1:{n}"]),
                  _WORD.map(lambda v: ["--scenario", v])],
        "dataset": [],
        # an unknown flag (never a prefix of --help or --json: argparse takes abbreviations)
        "presets": [_WORD.map(lambda v: "--" + (v.strip("- ") or "x")).filter(
            lambda f: not any(o.startswith(f) for o in ("--help", "--json"))).map(lambda f: [f])],
        "render": [st.one_of(_NEG_INT, _HUGE_INT).map(lambda v: ["--width", v]),
                   _WORD.map(lambda v: ["--preset", v])],
    }
    return st.one_of(*common[command]) if common[command] else st.nothing()


def _nested(depth):
    v = [1.0, 2.0]
    for _ in range(depth):
        v = [v]
    return v


_SPEC_BAD = st.one_of(
    st.sampled_from(["operating", "stiffness", "pitting", "noise", "faults"]).flatmap(
        lambda k: st.one_of(st.integers(), st.text(max_size=5), st.lists(st.integers(), max_size=3))
        .map(lambda v: {k: v})),
    st.sampled_from(["examples", "revolutions", "samples_per_rev"]).flatmap(
        lambda k: st.one_of(st.integers(max_value=0), st.integers(min_value=10**13),
                            st.floats(allow_nan=True), st.text(max_size=4)).map(lambda v: {k: v})),
    # the seed's allowed range is 0 <= seed < 2**63: only values outside it are bad
    st.one_of(st.integers(max_value=-1), st.integers(min_value=2**63),
              st.floats(allow_nan=True), st.text(max_size=4)).map(lambda v: {"seed": v}),
    st.integers(9, 300).map(lambda d: {"operating": {"load_factor": {"uniform": _nested(d)}}}),
    st.text(alphabet="qxz", min_size=1, max_size=6).map(lambda k: {k: 1}),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(command=st.sampled_from(["simulate", "modes", "diagnose", "sweep", "presets", "render"]),
       data=st.data())
def test_cli_property_bad_arguments_exit_2_or_3_with_one_line(command, data, tmp_path):
    """Any subcommand with one generated bad option: exit 2 (or 3), one line, no traceback."""
    argv = [command, *data.draw(_bad_option(command))]
    if command == "sweep":
        argv += ["--quiet", "--workers", "0", "--out", str(tmp_path / "p.parquet")]
    if command == "render" and "--preset" not in argv:
        argv += ["--preset", "fig2", "--out", str(tmp_path / "p.png")]
    code, out, err = run(*argv)
    assert code in (2, 3), (argv, code, err)
    assert err.count("\n") == 1 and err.endswith("\n") and "Traceback" not in err, (argv, err)
    assert err.startswith("gearcore: ")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(spec=_SPEC_BAD, raw=st.binary(max_size=64))
def test_cli_property_bad_dataset_specs_and_parameter_files(spec, raw, tmp_path):
    """Generated bad specs and byte garbage as a parameter file: exit 2, one line."""
    code, out, err = run("dataset", "--spec", spec_file(tmp_path, json.dumps(spec)), "--out",
                         str(tmp_path / "d"), "--quiet", "--workers", "0")
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, (spec, err)
    path = tmp_path / "garbage.json"
    path.write_bytes(b"\x00" + raw)  # never a JSON object
    code, out, err = run("modes", "--params", str(path))
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, (raw, err)
