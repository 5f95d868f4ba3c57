"""The labelled fault dataset: labels match the parameters that made each row, draws are
reproducible per example, the stored averages are the averages of the run, and a
re-run resumes."""

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore.cli import main
from gearcore.studies.dataset import dataset, draw_example, load_spec
from gearcore.diagnostics.signals import measure
from gearcore.diagnostics.tsa import average

SPEC = {"examples": 8, "seed": 3, "revolutions": 3, "samples_per_rev": 256,
        "faults": {"healthy": 1, "stiffness": 1, "broken": 1, "pitting": 1},
        "operating": {"load_factor": {"uniform": [0.6, 1.0]}},
        "noise": {"snr_db": {"uniform": [10, 30]}, "random_level": 0.1}}


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    return dataset(SPEC, tmp_path_factory.mktemp("ds"), workers=0, progress=False)


def test_labels_agree_with_the_parameters(table):
    rows = table.to_pylist()
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)
    assert {r["label"] for r in rows} <= {"healthy", "stiffness", "broken", "pitting"}
    for r in rows:
        faults = json.loads(r["params"])["faults"]
        if r["label"] == "healthy":
            assert faults == [] and r["fault_tooth"] == -1
        else:
            assert len(faults) == 1 and faults[0]["kind"] == r["label"]
            assert faults[0]["tooth"] == r["fault_tooth"]
        if r["label"] == "stiffness":
            assert faults[0]["factor"] == r["stiffness_factor"]
        if r["label"] == "pitting":
            assert faults[0]["depth_um"] == r["pit_depth_um"] and r["pit_start"] < r["pit_end"]
        else:
            assert r["pit_start"] is None
        assert 0.6 <= r["load_factor"] <= 1.0 and 10 <= r["snr_db"] <= 30
        assert len(r["tsa"]) == 256 and len(r["tsa_clean"]) == 256


def test_stored_average_is_the_average_of_the_run(table):
    r0 = table.to_pylist()[0]
    values = json.loads(r0["params"])
    res = gearcore.simulate(values)
    m = measure(res, random_level=r0["random_level"], snr_db=r0["snr_db"], seed=values["seed"])
    a = average(m, "pinion", 3)
    full = np.fft.rfft(a.x)[:129]
    truth = np.fft.irfft(full, n=256) * (256 / a.x.size)  # band-limited to the stored length
    assert_allclose(r0["tsa"], truth, rtol=1e-5, atol=1e-4 * np.ptp(truth))


def test_draws_do_not_depend_on_the_number_of_examples():
    a = draw_example(load_spec(SPEC), 5)
    b = draw_example(load_spec({**SPEC, "examples": 500}), 5)
    assert a == b


def test_faulty_examples_show_higher_fm4(table):
    rows = table.to_pylist()
    healthy = [r["fm4"] for r in rows if r["label"] == "healthy"]
    cracked = [r["fm4"] for r in rows if r["label"] in ("stiffness", "broken")
               and r["stiffness_factor"] < 0.3]
    if healthy and cracked:
        assert min(cracked) > max(healthy)


def test_resume_and_cli(tmp_path, table):
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({**SPEC, "examples": 9}))
    out_dir = tmp_path / "out"
    dataset(SPEC, out_dir, workers=0, progress=False)
    import io
    buf, err = io.StringIO(), io.StringIO()
    code = main(["dataset", "--spec", str(spec), "--out", str(out_dir), "--workers", "0", "--quiet"],
                out=buf, err=err)
    assert code == 0, err.getvalue()
    assert buf.getvalue().startswith(f"wrote 9 examples to {out_dir / 'dataset.parquet'}")
    from gearcore.studies.table import read_table
    t = read_table(out_dir / "dataset.parquet")
    assert t.num_rows == 9
    assert t.slice(0, 8).column("fm4").to_pylist() == table.column("fm4").to_pylist()


def test_bad_specs_name_the_key():
    for spec, word in (({"examples": 0}, "examples"), ({"bogus": 1}, "bogus"),
                       ({"faults": {"cracked": 1}}, "faults"), ({"tooth": 99}, "tooth"),
                       ({"operating": {"C": {"uniform": [2, 1]}}}, "operating.C")):
        with pytest.raises(ValueError, match=word):
            load_spec(spec)
