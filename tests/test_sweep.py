"""Sweeps: the table against direct runs, resuming, and the same table on Dask.

The truth for a row is a direct `gearcore.simulate` of the same parameters;
the truth for a resumed or distributed sweep is the same sweep run in one go
in this process.
"""

import io
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore.cli import main
from gearcore.studies.sweep import _chunks, expand, fig5_points, local_cluster, resonance_points, sweep
from gearcore.studies.table import read_table

GRID = {"e1_um": [5.0, 15.0], "C_s": [0.0, 50.0]}


def same_table(a, b):
    """Equal column names and values, NaN equal to NaN."""
    assert a.column_names == b.column_names
    for name in a.column_names:
        x, y = a.column(name).to_pylist(), b.column(name).to_pylist()
        assert len(x) == len(y), name
        for u, v in zip(x, y):
            if isinstance(u, float) and isinstance(v, float) and math.isnan(u) and math.isnan(v):
                continue
            assert u == v, (name, u, v)


@pytest.fixture(scope="module")
def serial():
    return sweep(GRID, seeds=2, workers=0, progress=False)


def test_expand_orders_the_grid_and_the_seeds():
    pts = expand({"a_e": [0.1, 0.5], "e1_um": [1.0, 2.0]}, seeds=2, seed0=7)
    assert [(p["a_e"], p["e1_um"], p["seed"]) for p in pts[:5]] == [
        (0.1, 1.0, 7), (0.1, 1.0, 8), (0.1, 2.0, 7), (0.1, 2.0, 8), (0.5, 1.0, 7)]
    assert len(pts) == 8
    with pytest.raises(ValueError, match="nope"):
        expand({"nope": [1]})
    with pytest.raises(ValueError, match="seeds"):
        expand({"seed": [1, 2]}, seeds=2)


def test_rows_match_direct_runs(serial):
    assert serial.num_rows == 8
    rows = serial.to_pylist()
    assert [r["point"] for r in rows] == list(range(8))
    assert all(r["status"] == "ok" for r in rows)
    for row in rows[::3]:
        r = gearcore.simulate(e1_um=row["e1_um"], C_s=row["C_s"], seed=row["seed"])
        s = r.summary()["4"]
        assert row["Kd_max"] == s["Kd"]["max"]
        assert row["Da_rms"] == s["Da"]["rms"]
        assert row["Ad_min"] == s["Ad"]["min"]
        assert_allclose(row["N"], r.meta["N"])
    # seeds change the measured-like noise, so indicators differ between seeds of one point
    assert rows[0]["fm4"] != rows[1]["fm4"] and rows[0]["Kd_max"] == rows[1]["Kd_max"]


def test_resume_runs_only_missing_points(tmp_path, serial):
    out = tmp_path / "s.parquet"
    sweep({"e1_um": [5.0], "C_s": [0.0, 50.0]}, seeds=2, workers=0, out=out, progress=False)
    totals = []
    table = sweep(GRID, seeds=2, workers=0, out=out, progress=lambda d, n: totals.append(n))
    assert totals[0] == 4  # 4 of 8 were done already
    same_table(table, serial)
    same_table(read_table(out), serial)
    totals.clear()
    sweep(GRID, seeds=2, workers=0, out=out, progress=lambda d, n: totals.append(n))
    assert totals[0] == 0


def test_resume_after_interruption(tmp_path, serial):
    out = tmp_path / "cut.parquet"
    seen = []

    def stop_after_three(done, total):
        seen.append(done)
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(GRID, seeds=2, workers=0, out=out, chunk_size=1, progress=stop_after_three)
    assert not out.exists() and len(list((tmp_path / "cut.parquet.parts").iterdir())) == 3
    totals = []
    table = sweep(GRID, seeds=2, workers=0, out=out, progress=lambda d, n: totals.append(n))
    assert totals[0] == 5
    same_table(table, serial)
    assert not (tmp_path / "cut.parquet.parts").exists()


def test_failed_points_are_recorded_not_raised():
    t = sweep({"n_rated_rpm": [980.0, 1200.0]}, workers=0, progress=False, indicators=False)
    status = t.column("status").to_pylist()
    assert status[0] == "ok" and status[1].startswith("bad input") and "n_rated_rpm" in status[1]
    assert math.isnan(t.column("Kd_max").to_pylist()[1])


def test_full_scenario_has_per_period_columns():
    t = sweep(points=[{}], base={"t_runup": 0.3, "t_free": 0.1, "t_ramp": 0.1, "t_const": 0.2,
                                 "samples_per_mesh": 32},
              scenario="full", workers=0, progress=False)
    names = t.column_names
    assert "Kd_max_p1" in names and "Kd_max_p4" in names and "fm4" in names
    assert t.column("status").to_pylist() == ["ok"]


def test_named_curve_points():
    values, pts = resonance_points(N=[0.5, 1.0])
    p = gearcore.GearboxParams.from_dict({**values, **pts[1]})
    assert_allclose(gearcore.modes(p).N, 1.0, rtol=1e-3)
    f5 = fig5_points([0.0, 10.0])
    assert [(q["a_e"], q["e1_um"]) for q in f5] == [(0.1, 0.0), (0.1, 10.0), (0.5, 0.0), (0.5, 10.0),
                                                   (0.5, -0.0), (0.5, -10.0)]


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_dask_gives_the_same_table_as_the_local_pool(dask_client, serial):
    pool = sweep(GRID, seeds=2, workers=2, progress=False)
    on_dask = sweep(GRID, seeds=2, dask=dask_client.scheduler.address, progress=False)
    same_table(pool, serial)
    same_table(on_dask, pool)


def test_local_cluster_workers_keep_freed_memory(monkeypatch):
    # without Dask's MALLOC_TRIM_THRESHOLD_ a run's arrays are not faulted in afresh each time
    distributed = pytest.importorskip("distributed")
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with local_cluster(1) as cluster, distributed.Client(cluster) as client:
        seen = client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                   dask_config("distributed.worker.profile.enabled")))
    assert list(seen.values()) == [(None, False)]


def dask_config(key):
    import dask.config

    return dask.config.get(key)


def test_tasks_cover_the_points_in_order_and_shrink_at_the_end():
    todo = list(range(200))
    for size, workers in ((12, 2), (25, 1), (1, 2), (32, 4)):
        chunks = _chunks(todo, size, workers)
        assert [i for c in chunks for i in c] == todo
        assert max(len(c) for c in chunks) <= size
        if workers > 1:
            assert len(chunks[-1]) == 1  # the last tasks are single points
        else:
            assert all(len(c) == size for c in chunks[:-1])


def test_cli_sweep_on_dask_local(tmp_path):
    out = tmp_path / "cli.parquet"
    buf, err = io.StringIO(), io.StringIO()
    code = main(["sweep", "--grid", "e1_um=5,15", "--dask", "local", "--workers", "1", "--quiet",
                 "--no-indicators", "--out", str(out)], out=buf, err=err)
    assert code == 0, err.getvalue()
    assert buf.getvalue().startswith(f"wrote 2 rows to {out}")
    local = sweep({"e1_um": [5.0, 15.0]}, workers=0, progress=False, indicators=False,
                  signal={"revolutions": None})
    same_table(read_table(out), local)


def test_cli_sweep_bad_grid_is_exit_2(tmp_path):
    err = io.StringIO()
    code = main(["sweep", "--grid", "e1_um", "--out", str(tmp_path / "x.parquet")],
                out=io.StringIO(), err=err)
    assert code == 2 and "NAME=V1,V2" in err.getvalue()
    code = main(["sweep", "--grid", "nope=1,2", "--out", str(tmp_path / "x.parquet")],
                out=io.StringIO(), err=io.StringIO())
    assert code == 2
