"""The Diagnostics and Sweep tabs: they draw what gearcore computes, and only data changes."""

import pytest

pn = pytest.importorskip("panel")

import gearcore  # noqa: E402
from app.diagnostics_view import DiagnosticsView  # noqa: E402
from app.sweep_view import MAX_SWEEP_FILE_BYTES, SweepView  # noqa: E402
from gearcore.diagnostics.indicators import diagnose  # noqa: E402
from gearcore.studies.sweep import sweep  # noqa: E402


def test_diagnostics_view_shows_the_diagnosis_and_keeps_its_figures():
    p = gearcore.GearboxParams(faults=[{"kind": "stiffness", "tooth": 3, "factor": 0.075}])
    v = DiagnosticsView(p, revolutions=4)
    figs = v._figures
    d = diagnose(p, revolutions=4, snr_db=20.0, seed=0, baseline=True)
    assert list(v.src_avg.data["tsa"]) == list(d.average.x)
    row = v.src_ind.data["name"].index("fm4")
    assert v.src_ind.data["value"][row] == d.indicators["fm4"]
    assert v.src_ind.data["healthy"][row] == d.baseline["fm4"]
    v.revolutions = 6
    assert v._figures is figs and v.diagnosis.average.revolutions == 6
    v.show(gearcore.simulate(show_mesh=20))  # a Result: its parameters, healthy
    assert v.diagnosis.result.params.faults == []


def test_sweep_view_draws_one_curve_per_group():
    t = sweep({"e1_um": [5.0, 10.0], "C_s": [0.0, 50.0]}, workers=0, progress=False,
              indicators=False)
    s = SweepView(t)
    s.x, s.group = "e1_um", "C_s"
    s.y = ["Kd_max"]
    assert s.src.data["label"] == ["Kd_max, C_s = 0.0", "Kd_max, C_s = 50.0"]
    assert list(s.src.data["ys"][1]) == t.column("Kd_max").to_pylist()[1::2]


def test_sweep_view_loads_an_uploaded_sweep_file_and_refuses_a_bad_or_large_one():
    import io

    import pyarrow.parquet as pq

    t = sweep({"e1_um": [5.0, 10.0]}, workers=0, progress=False, indicators=False)
    buf = io.BytesIO()
    pq.write_table(t, buf)
    s = SweepView()
    assert s._upload.max_file_size == "10MB" and s._upload.max_bytes == MAX_SWEEP_FILE_BYTES
    s._upload.on_file("e.parquet", buf.getvalue())
    assert s._status.object == "e.parquet: 2 rows" and s.x is not None
    shown = dict(s.src.data)
    s._upload.on_file("notes.txt", b"not parquet")
    assert s._status.object.startswith("**Not a sweep table:**")
    s._upload.on_too_large("huge.parquet", MAX_SWEEP_FILE_BYTES + 1)
    assert "huge.parquet" in s._status.object and str(MAX_SWEEP_FILE_BYTES) in s._status.object
    assert s.src.data == shown  # the curves shown are kept
