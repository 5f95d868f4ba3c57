"""Time of `gearcore fit` on a 30-revolution record sampled at 25.6 kHz.

    python -m benchmarks.fit [--repeats 3] [--workers 2] [--json]

A measured-like record of the default gearbox with a cracked pinion tooth
(factor 0.4) is written as a two-channel float32 WAV (`gearcore.diagnostics.measurement.
synthetic_record`: 1 % speed drift, two housing modes, 15 dB SNR), then the
command ``python -m gearcore.cli fit --measurement rec.wav --params gb.json
--json --workers N`` is run `--repeats` times as a user would run it: each
time a new process, with its imports, its worker processes' start-up and the
whole search (coarse grid, fine scan, least squares).  Printed: every wall
time, their median, the target (60 s on a 2-core machine), and, for scale,
the median time of one steady solve of the same length measured in the same
run, with the ratio of the two.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gearcore import GearboxParams, simulate
from gearcore.diagnostics.measurement import synthetic_record, write_table

ROOT = Path(__file__).resolve().parent.parent

TARGET_S = 60.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    p = GearboxParams()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rec = synthetic_record(p.copy(faults=[{"kind": "stiffness", "tooth": 7, "factor": 0.4}]), 30,
                               fs=25600.0, snr_db=15.0, seed=1)
        write_table(tmp / "rec.wav", rec["fs"], {"accel": rec["accel"], "tach": rec["tach"]})
        (tmp / "gb.json").write_text(p.to_json())
        seconds = rec["accel"].size / rec["fs"]
        cmd = [sys.executable, "-m", "gearcore.cli", "fit", "--measurement", str(tmp / "rec.wav"),
               "--params", str(tmp / "gb.json"), "--json", "--workers", str(args.workers)]
        times, doc = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600,
                                 env={**os.environ, "PYTHONPATH": str(ROOT)})
            times.append(time.perf_counter() - t0)
            if out.returncode != 0:
                sys.exit(f"gearcore fit failed ({out.returncode}): {out.stderr.strip()[-400:]}")
            doc = json.loads(out.stdout)
    # one steady solve of the record's length, for scale
    q = p.copy(show_mesh=32 * p.z1, settle_mesh=2 * p.z1)
    simulate(q)
    solve = []
    for _ in range(5):
        t0 = time.perf_counter()
        simulate(q)
        solve.append(time.perf_counter() - t0)
    med, med_solve = statistics.median(times), statistics.median(solve)
    res = {"record_s": seconds, "fs_hz": 25600.0, "revolutions": doc["revolutions"],
           "verdict": doc["verdict"], "tooth": doc["tooth"], "estimates": doc["estimates"],
           "workers": args.workers, "fit_s": times, "fit_median_s": med, "target_s": TARGET_S,
           "one_solve_s": med_solve, "ratio_fit_over_one_solve": med / med_solve,
           "cpus": os.cpu_count()}
    if args.json:
        print(json.dumps(res, indent=2))
        return
    print(f"record: {doc['revolutions']} revolutions, {seconds:.2f} s at 25.6 kHz, WAV float32, "
          f"2 channels; verdict {doc['verdict']} tooth {doc['tooth']} {doc['estimates']}")
    print(f"gearcore fit --workers {args.workers}: " + ", ".join(f"{t:.2f}" for t in times)
          + f" s; median {med:.2f} s (target <= {TARGET_S:g} s on 2 cores: "
          + ("met" if med <= TARGET_S else "NOT met") + ")")
    print(f"one steady solve of the record's length: median {med_solve * 1e3:.1f} ms; "
          f"fit / solve = {med / med_solve:.0f}")


if __name__ == "__main__":
    main()
