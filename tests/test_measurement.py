"""Reading recorder files, the tach's edges, the average of a record (gearcore.diagnostics.measurement)."""

import io
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearcore import GearboxParams
from gearcore.diagnostics import measurement as gm
from gearcore.cli import main
from gearcore.diagnostics.measurement import (MeasurementError, analyse, load_measurement, read_table,
                                              synthetic_record, tach_edges, tooth_energy, write_table)


@pytest.fixture(scope="module")
def channels():
    rng = np.random.default_rng(5)
    fs = 8000.0
    n = 4000
    return fs, {"accel": rng.standard_normal(n), "tach": ((np.arange(n) - 100) % 400 < 40) * 5.0,
                "mic": rng.standard_normal(n) * 0.1}


@pytest.mark.parametrize("name", ["r.csv", "r.npz", "r.parquet", "r.uff"])
def test_read_table_round_trip(tmp_path, channels, name):
    fs, ch = channels
    path = tmp_path / name
    write_table(path, fs, ch)
    t = read_table(path)
    assert t.names == list(ch)
    assert t.fs == pytest.approx(fs, rel=1e-6)
    for got, want in zip(t.data, ch.values()):
        assert_allclose(got, want, rtol=1e-5 if name.endswith(".uff") else 1e-6, atol=1e-9)


@pytest.mark.parametrize("dtype", ["int16", "int32", "float32"])
def test_read_wav_multichannel(tmp_path, channels, dtype):
    fs, ch = channels
    path = tmp_path / "r.wav"
    factor = write_table(path, fs, ch, wav_dtype=dtype)
    # read back by scipy's own reader as the independent truth of what the file holds
    from scipy.io import wavfile

    rate, raw = wavfile.read(path)
    assert raw.dtype == np.dtype(dtype) and raw.shape == (4000, 3)
    t = read_table(path)
    assert t.fs == rate and t.names == ["0", "1", "2"]
    for i, want in enumerate(ch.values()):
        # quantisation step of the integer formats
        tol = {"int16": 1.0 / 2**15, "int32": 1e-9, "float32": 1e-7}[dtype] * np.max(np.abs(
            np.stack(list(ch.values()))))
        assert_allclose(t.data[i] * factor, want, atol=2 * tol + 1e-7 * np.abs(want).max())


def test_channels_by_name_and_index_and_scale(tmp_path, channels):
    fs, ch = channels
    path = tmp_path / "r.csv"
    write_table(path, fs, ch)
    by_name = load_measurement(path, channels="accel=mic,tach=tach", scale=9.81)
    by_index = load_measurement(path, channels={"accel": "2", "tach": "1"}, scale=9.81)
    assert_allclose(by_name.accel, ch["mic"] * 9.81, rtol=1e-6, atol=1e-9)
    assert_allclose(by_index.accel, by_name.accel)
    assert by_name.pulses.size == 10
    with pytest.raises(MeasurementError, match="no such channel"):
        load_measurement(path, channels="accel=7")


def test_tach_edges_hysteresis_and_debounce():
    fs = 50_000.0
    t = np.arange(int(0.5 * fs)) / fs
    period = 0.02  # 50 revolutions per second
    truth = np.arange(0.003, t[-1] - 0.005, period)
    v = np.zeros_like(t)
    for e in truth:
        v[(t >= e) & (t < e + 0.002)] = 5.0
        # contact bounce: two short dips right after the edge, 60 and 120 us later
        for d in (60e-6, 120e-6):
            v[(t >= e + d) & (t < e + d + 20e-6)] = 0.3
    v += np.random.default_rng(0).normal(0, 0.15, t.size)  # noise on the level
    found = tach_edges(t, v)
    assert found.size == truth.size
    assert np.max(np.abs(found - truth)) < 2 / fs
    # without debouncing the bounces would count as edges
    raw = np.flatnonzero((v[1:] >= 2.5) & (v[:-1] < 2.5))
    assert raw.size > truth.size


def test_pulses_per_rev_gives_the_same_average(tmp_path):
    p = GearboxParams()
    rec = synthetic_record(p, 6, snr_db=None, drift=0.0, random_level=0.0, tones=())
    # a 4-pulse wheel on the pinion: edges where phi2 passes k*pi/2
    from gearcore.diagnostics.signals import shaft_angle, tachometer

    run = rec["result"]
    tach4 = tachometer(run.t, 4 * shaft_angle(run, "pinion"), width_deg=30.0)
    # start the record just before a revolution mark: the first edge is then the mark for both
    t = run.t - run.t[0]
    first = gm.tach_edges(t, rec["tach"])[0]
    i0 = int(first * rec["fs"]) - 3
    write_table(tmp_path / "a.npz", rec["fs"], {"accel": rec["accel"][i0:], "tach": rec["tach"][i0:]})
    write_table(tmp_path / "b.npz", rec["fs"], {"accel": rec["accel"][i0:], "tach": tach4[i0:]})
    a1 = analyse(load_measurement(tmp_path / "a.npz"), p.z1)
    a4 = analyse(load_measurement(tmp_path / "b.npz", pulses_per_rev=4), p.z1)
    assert a1.revolutions == a4.revolutions
    assert_allclose(a4.x, a1.x, atol=2e-3 * np.abs(a1.x).max())


def test_tach_offset_teeth_turns_the_average(tmp_path):
    p = GearboxParams(faults=[{"kind": "broken", "tooth": 4}])
    kw = dict(snr_db=None, drift=0.0, random_level=0.0, tones=())
    base = synthetic_record(p, 5, **kw)
    moved = synthetic_record(p, 5, tach_offset_teeth=3, result=None, **kw)
    write_table(tmp_path / "a.npz", base["fs"], {"accel": base["accel"], "tach": base["tach"]})
    write_table(tmp_path / "b.npz", moved["fs"], {"accel": moved["accel"], "tach": moved["tach"]})
    a0 = analyse(load_measurement(tmp_path / "a.npz"), p.z1)
    a3 = analyse(load_measurement(tmp_path / "b.npz"), p.z1, tach_offset_teeth=3)
    wrong = analyse(load_measurement(tmp_path / "b.npz"), p.z1)
    scale = np.abs(a0.x).max()
    assert_allclose(a3.x, a0.x, atol=3e-3 * scale)
    assert np.abs(wrong.x - a0.x).max() > 0.1 * scale


def test_rpm_without_tach(tmp_path):
    p = GearboxParams()
    rec = synthetic_record(p, 6, snr_db=None, drift=0.0, random_level=0.0, tones=())
    write_table(tmp_path / "a.csv", rec["fs"], {"accel": rec["accel"]})
    r = load_measurement(tmp_path / "a.csv", rpm=rec["result"].meta["n_op_rpm"]
                         if "n_op_rpm" in rec["result"].meta else 60.0 / (rec["result"].meta["T"] * p.z1))
    assert r.speed_source == "rpm" and r.revolutions >= 5
    with pytest.raises(MeasurementError, match="one channel and no --rpm"):
        load_measurement(tmp_path / "a.csv")


def test_noise_left_in_the_average_matches_white_noise():
    """sigma/sqrt(N) for white noise of sigma on a zero signal (the sampled band: fs/2)."""
    fs, f1, N = 10_000.0, 25.0, 24
    n = int((N + 0.5) * fs / f1)
    t = np.arange(n) / fs
    sigma = 0.7
    x = np.random.default_rng(3).normal(0, sigma, n)
    pulses = np.arange(0.001, t[-1], 1 / f1)
    rec = gm.Record(t=t, fs=fs, accel=x, tach=None, pulses=pulses, pulses_per_rev=1,
                    speed_source="rpm")
    a = analyse(rec, 20)
    assert a.revolutions == pulses.size - 1
    assert a.noise_rms == pytest.approx(sigma / math.sqrt(a.revolutions), rel=0.1)


def test_tooth_energy_in_model_numbering():
    z1, M = 20, 2000
    d = np.zeros(M)
    k = 13
    d[k * 100 + 30:k * 100 + 60] = 1.0  # a burst inside tooth 13's mesh period
    e = tooth_energy(d, z1)
    assert e.sum() == pytest.approx(1.0)
    assert int(np.argmax(e)) == k and e[k] == pytest.approx(1.0)


# ---------------------------------------------------------------------------
# Bad files: one line, exit code 2 (gearcore fit)
# ---------------------------------------------------------------------------

def _fit_cli(tmp_path, path, *extra):
    (tmp_path / "g.json").write_text(GearboxParams().to_json())
    out, err = io.StringIO(), io.StringIO()
    code = main(["fit", "--measurement", str(path), "--params", str(tmp_path / "g.json"),
                 "--workers", "0", *extra], out=out, err=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def good_record():
    return synthetic_record(GearboxParams(), 6, snr_db=20)


def _bad(tmp_path, case, good_record):
    fs, a, k = good_record["fs"], good_record["accel"], good_record["tach"]
    if case == "not audio":
        p = tmp_path / "x.wav"
        p.write_bytes(b"this is not a RIFF file at all" * 10)
    elif case == "not a table":
        p = tmp_path / "x.csv"
        p.write_bytes(bytes(range(256)) * 4)
    elif case == "no tach edges":
        p = tmp_path / "x.npz"
        write_table(p, fs, {"accel": a, "tach": np.zeros_like(a)})
    elif case == "fewer than 3 revolutions":
        p = tmp_path / "x.npz"
        n = int(2.5 * fs * 60 / 980)
        write_table(p, fs, {"accel": a[:n], "tach": k[:n]})
    elif case == "sample rate under 4 times the mesh frequency":
        p = tmp_path / "x.npz"
        write_table(p, 1200.0, {"accel": a[::21], "tach": k[::21]})
    elif case == "NaN in the data":
        p = tmp_path / "x.npz"
        b = a.copy()
        b[1234] = np.nan
        write_table(p, fs, {"accel": b, "tach": k})
    elif case == "over the size limit":
        p = tmp_path / "x.npz"
        write_table(p, fs, {"accel": a, "tach": k})
    return p


BAD = {"not audio": "not a readable WAV", "not a table": "not",
       "no tach edges": "no tach edges", "fewer than 3 revolutions": "at least 3",
       "sample rate under 4 times the mesh frequency": "under 4 times the mesh frequency",
       "NaN in the data": "NaN", "over the size limit": "over the size limit"}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_file_one_line_exit_2(tmp_path, monkeypatch, case, good_record):
    if case == "over the size limit":
        monkeypatch.setattr(gm, "MAX_FILE_BYTES", 1000)
    path = _bad(tmp_path, case, good_record)
    code, out, err = _fit_cli(tmp_path, path)
    assert code == 2, err
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert BAD[case] in lines[0]
