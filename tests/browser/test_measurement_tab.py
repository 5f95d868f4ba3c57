"""The Measurement tab: upload a recorder's file, fit, use the fitted gearbox."""

import numpy as np
import pytest

from gearcore import GearboxParams
from gearcore.diagnostics.measurement import synthetic_record, write_table

pytestmark = [pytest.mark.browser, pytest.mark.slow]

SIGNALS = ("Kd", "Da", "Dv", "Kd1", "Ad")


@pytest.fixture(scope="module")
def big_wav(tmp_path_factory):
    """A 16-channel float32 WAV over 20 MB: accel (cracked tooth 7), tach and 14 other channels."""
    p = GearboxParams(faults=[{"kind": "stiffness", "tooth": 7, "factor": 0.4}])
    rec = synthetic_record(p, 205, snr_db=15.0, seed=3)
    rng = np.random.default_rng(0)
    chans = {"accel": rec["accel"], "tach": rec["tach"]}
    for i in range(14):
        chans[f"ch{i + 2}"] = rng.standard_normal(rec["accel"].size).astype(np.float32)
    path = tmp_path_factory.mktemp("meas") / "recorder.wav"
    write_table(path, rec["fs"], chans)
    data = path.read_bytes()
    assert len(data) > 20_000_000
    return data


def _model_value(pg, title):
    return pg.js("""(() => { for (const m of gc.doc()._all_models.values())
        if (m.title === arg && 'value' in m) return m.value; return null })()""".replace("arg", repr(title)))


def test_measurement_tab_upload_fit_and_use_the_fitted_gearbox(open_page, big_wav):
    pg = open_page()
    before = {s: pg.fingerprint(s) for s in SIGNALS}
    pg.page.get_by_text("Measurement", exact=True).first.click()
    pg.page.locator(".gc-meas-load input[type=file]").wait_for(state="attached", timeout=20_000)
    # a file that is not a table: one line saying so, the page stays usable
    pg.page.locator(".gc-meas-load input[type=file]").set_input_files(
        files=[{"name": "<b>notes</b>.csv", "mimeType": "text/csv", "buffer": bytes(range(256)) * 8}])
    bad = pg.wait_text("gc-meas-status", "not", timeout=60_000)
    assert "<b>notes</b>.csv" in bad and "not" in bad and len(bad.splitlines()) == 1
    assert pg.js("gc.model('gc-meas-fit').disabled") is True
    pg.page.locator(".gc-meas-load input[type=file]").set_input_files(
        files=[{"name": "recorder.wav", "mimeType": "audio/wav", "buffer": big_wav}])
    status = pg.wait_text("gc-meas-status", "revolutions", timeout=120_000)
    assert "205 revolutions" in status and "25600 Hz" in status
    # the raw signal with its revolution marks, the averages, the per-tooth bars
    assert pg.js("gc.src('meas_raw').data.t.length") > 1000
    assert pg.js("gc.src('meas_edges').data.t.length") > 100
    assert pg.js("gc.src('meas_avg').data.measured.length") > 1000
    assert pg.js("gc.src('meas_avg').data.model.filter(Number.isFinite).length") > 1000
    assert pg.js("gc.src('meas_teeth').data.tooth.length") == 20
    # the fit, with its progress bar
    pg.page.locator(".gc-meas-fit button").click()
    pg.wait("gc.model('gc-meas-progress') && gc.model('gc-meas-progress').visible", timeout=20_000)
    verdict = pg.wait_text("gc-meas-verdict", "Verdict:", timeout=120_000)
    assert "cracked, pinion tooth 7" in verdict
    assert pg.js("gc.model('gc-meas-progress').value") == 100
    ranking = pg.js("Array.from(gc.src('meas_rank').data.tooth)")
    assert ranking[0] == 7
    # use it: the controls take the fault, the five plots follow
    pg.page.locator(".gc-meas-use button").click()
    pg.wait_message("Loaded the fitted gearbox (cracked, tooth 7)", timeout=20_000)
    for s in SIGNALS:
        pg.wait(f"gc.ready() && gc.fingerprint('{s}') !== arg", arg=before[s], timeout=60_000)
    assert _model_value(pg, "fault kind") == "stiffness"
    assert pg.js("window.location.search").count("faults") == 1
