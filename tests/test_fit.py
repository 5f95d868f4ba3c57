"""Known-answer tests of `gearcore fit` (gearcore.diagnostics.fit) on measured-like records.

The records come from the project's own measured-like signal generator
(`gearcore.diagnostics.measurement.synthetic_record`: a steady run replayed with 1 % speed
drift, through two housing modes at 2.3 and 5.7 kHz -- not a path the fit
knows, it estimates one -- plus another shaft's tones, random vibration and
white sensor noise at 10-20 dB SNR), 20 to 30 revolutions at 25.6 kHz.  The
truth is the fault put into the simulation.

The coarse grid's model runs do not depend on the record (only on the
gearbox and the number of orders), so they are solved once here and handed to
every fit of a record of the same length in orders; each fit still solves its
own fine scan and least-squares refinement.
"""

import io
import json

import numpy as np
import pytest

from gearcore import GearboxParams
from gearcore.diagnostics import fit as F
from gearcore.cli import main
from gearcore.diagnostics.measurement import Record, analyse, synthetic_record, tach_edges, write_table
from gearcore.model.simulate import SimulationError, simulate

P = GearboxParams()
Z1 = P.z1


def average_of(rec):
    t = np.arange(rec["accel"].size) / rec["fs"]
    r = Record(t=t, fs=rec["fs"], accel=rec["accel"], tach=rec["tach"],
               pulses=tach_edges(t, rec["tach"]), pulses_per_rev=1, speed_source="tach")
    return analyse(r, Z1)


def record(faults, revolutions, snr_db, seed, result=None):
    return average_of(synthetic_record(P.copy(faults=faults), revolutions, snr_db=snr_db,
                                       drift=0.01, seed=seed, result=result))


@pytest.fixture(scope="module")
def healthy_run():
    # one steady run long enough for every healthy record: only the noise differs between seeds
    return simulate(P.copy(show_mesh=33 * Z1, settle_mesh=2 * Z1))


@pytest.fixture(scope="module")
def grid(healthy_run):
    a = record([], 25, 10.0, 0, result=healthy_run)
    cands, jobs = F.grid_jobs(P.to_dict(), a.spectrum.size - 1)
    return a.spectrum.size, [s for job in jobs for s in F.model_spectra(*job)]


def fit(a, grid, baseline=None):
    size, spectra = grid
    return F.fit_record(a, P, baseline, spectra=spectra if a.spectrum.size == size else None)


FAULTY = [  # (fault, revolutions, SNR [dB], seed)
    ({"kind": "stiffness", "tooth": 0, "factor": 0.5}, 20, 10.0, 1),
    ({"kind": "stiffness", "tooth": 19, "factor": 0.3}, 25, 10.0, 2),
    ({"kind": "stiffness", "tooth": 8, "factor": 0.1}, 20, 15.0, 3),
    ({"kind": "stiffness", "tooth": 13, "factor": 0.05}, 30, 20.0, 4),
    ({"kind": "broken", "tooth": 6}, 20, 10.0, 5),
    ({"kind": "broken", "tooth": 17}, 30, 20.0, 6),
    ({"kind": "pitting", "tooth": 9, "depth_um": 8.0, "start": 0.35, "end": 0.65}, 25, 15.0, 7),
]
KIND = {"stiffness": "cracked", "broken": "broken", "pitting": "pitted"}


@pytest.fixture(scope="module")
def faulty_fits(grid, healthy_run):
    out = []
    for fault, revs, snr, seed in FAULTY:
        a = record([fault], revs, snr, seed)
        b = record([], revs, snr, seed + 100, result=healthy_run)
        out.append((fault, fit(a, grid), fit(a, grid, baseline=b)))
    return out


def test_faulty_tooth_found_in_every_cracked_and_broken_case(faulty_fits):
    for fault, res, _ in faulty_fits:
        assert res.verdict == KIND[fault["kind"]], (fault, res.verdict, res.ranking[:3])
        assert res.tooth == fault["tooth"], (fault, res.tooth)
        assert res.ranking[0]["tooth"] == fault["tooth"]
        assert res.uncertainty["lr_statistic"] > res.uncertainty["threshold"]


def test_stiffness_factor_within_0_1(faulty_fits):
    cracked = [(f, r) for f, r, _ in faulty_fits if f["kind"] == "stiffness"]
    assert len(cracked) == 4
    for fault, res in cracked:
        assert abs(res.estimates["factor"] - fault["factor"]) <= 0.1, (fault, res.estimates)


def test_pit_depth_estimated(faulty_fits):
    (fault, res, _), = [x for x in faulty_fits if x[0]["kind"] == "pitting"]
    assert res.estimates["depth_um"] == pytest.approx(fault["depth_um"], rel=0.25)


def test_same_verdict_with_and_without_baseline(faulty_fits, grid, healthy_run):
    for fault, res, with_base in faulty_fits:
        assert (with_base.verdict, with_base.tooth) == (res.verdict, res.tooth), fault
        assert with_base.uncertainty["path"] == "baseline"
        assert res.uncertainty["path"] == "estimated from the measurement"
        assert "lower" in res.uncertainty["certainty"]
    a = record([], 25, 10.0, 400, result=healthy_run)
    b = record([], 25, 10.0, 401, result=healthy_run)
    assert fit(a, grid).verdict == fit(a, grid, baseline=b).verdict == "healthy"


def test_healthy_records_no_false_alarm_in_20_seeds(grid, healthy_run):
    lr = []
    for seed in range(20):
        snr = (10.0, 15.0, 20.0)[seed % 3]
        res = fit(record([], 20 + seed % 11, snr, 1000 + seed, result=healthy_run), grid)
        assert res.verdict == "healthy" and res.tooth is None and res.estimates == {}, (seed, res.ranking[:2])
        lr.append(res.uncertainty["lr_statistic"])
    # the stated test: Bonferroni level of chi2(1) at alpha/(2*z1)
    from scipy.stats import chi2

    assert res.uncertainty["threshold"] == pytest.approx(chi2.isf(F.DEFAULT_ALPHA / (2 * Z1), 1))
    assert max(lr) < res.uncertainty["threshold"]


def test_healthy_chi_square_matches_its_degrees_of_freedom(grid, healthy_run):
    """Under the healthy model the residual statistic is chi-square with 2|U| dof: the noise
    estimate from the revolution-to-revolution spread is right to within 20 %."""
    res = fit(record([], 25, 15.0, 77, result=healthy_run), grid)
    u = res.uncertainty
    assert 0.8 < u["chi2_healthy"] / u["dof"] < 1.2


# ---------------------------------------------------------------------------
# The command line
# ---------------------------------------------------------------------------

def test_cli_fit_json_object(tmp_path, capsys):
    rec = synthetic_record(P.copy(faults=[{"kind": "stiffness", "tooth": 11, "factor": 0.4}]), 20,
                           snr_db=15.0, seed=9)
    write_table(tmp_path / "m.parquet", rec["fs"], {"accel": rec["accel"], "tach": rec["tach"]})
    (tmp_path / "g.json").write_text(P.to_json())
    out, err = io.StringIO(), io.StringIO()
    code = main(["fit", "--measurement", str(tmp_path / "m.parquet"), "--params",
                 str(tmp_path / "g.json"), "--json", "--workers", "0"], out=out, err=err)
    assert code == 0, err.getvalue()
    doc = json.loads(out.getvalue())
    assert set(doc) == {"verdict", "tooth", "estimates", "uncertainty", "ranking", "revolutions",
                        "speed_rpm"}
    assert doc["verdict"] == "cracked" and doc["tooth"] == 11
    assert set(doc["estimates"]) == {"factor"} and abs(doc["estimates"]["factor"] - 0.4) <= 0.1
    assert doc["revolutions"] == 20
    assert doc["speed_rpm"] == pytest.approx(simulate(P, show_mesh=1).meta["n_op_rpm"], rel=0.01)
    assert all(set(r) == {"kind", "tooth", "score"} for r in doc["ranking"])
    assert len(doc["ranking"]) == 2 * Z1
    # the Python API on the same file gives the same answer
    api = F.fit(tmp_path / "m.parquet", P)
    assert (api.verdict, api.tooth) == (doc["verdict"], doc["tooth"])
    assert api.estimates["factor"] == pytest.approx(doc["estimates"]["factor"], rel=1e-9)
    progress = capsys.readouterr().err  # progress goes to the process's stderr
    assert "fit: solving" in progress and "fit: refining" in progress


def test_cli_fit_solver_failure_exit_3(tmp_path, monkeypatch):
    rec = synthetic_record(P, 5, snr_db=20.0, seed=1)
    write_table(tmp_path / "m.npz", rec["fs"], {"accel": rec["accel"], "tach": rec["tach"]})
    (tmp_path / "g.json").write_text(P.to_json())

    def failing(*args, **kw):
        raise SimulationError("step budget", 0.01)

    monkeypatch.setattr(F, "model_spectrum", failing)
    err = io.StringIO()
    code = main(["fit", "--measurement", str(tmp_path / "m.npz"), "--params", str(tmp_path / "g.json"),
                 "--workers", "0"], out=io.StringIO(), err=err)
    assert code == 3
    assert "solver failure" in err.getvalue()


def test_cli_fit_rejects_a_gearbox_with_faults(tmp_path):
    rec = synthetic_record(P, 5, snr_db=20.0, seed=1)
    write_table(tmp_path / "m.npz", rec["fs"], {"accel": rec["accel"], "tach": rec["tach"]})
    (tmp_path / "g.json").write_text(P.copy(faults=[{"kind": "broken", "tooth": 1}]).to_json())
    err = io.StringIO()
    code = main(["fit", "--measurement", str(tmp_path / "m.npz"), "--params", str(tmp_path / "g.json"),
                 "--workers", "0"], out=io.StringIO(), err=err)
    assert code == 2 and "faults" in err.getvalue()
