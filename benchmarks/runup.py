"""Run-up views of a full run: spectrogram, order map, speed map (Campbell background).

    python -m benchmarks.runup [--repeat N]

Prints, in one run on this machine, for the default gearbox's full run
(146,347 samples at 41.8 kHz, 3.5 s):
- the median wall time of the views (`gearcore.diagnostics.analysis.runup_views` after the
  shaft speed from the simulated shaft angle), the target being <= 1 s;
- the parts: the spectrogram of the whole run (scipy.signal.ShortTimeFFT) and
  the order and speed maps of the run-up (period 1);
- as a baseline measured in the same run, the median wall time of the full run's
  solve (`gearcore.simulate(None, "full")`) and of one scipy.signal.spectrogram
  of the same signal, and the ratios.
"""

import argparse
import statistics
import sys
import time

import numpy as np
import scipy.signal

import gearcore
from gearcore.diagnostics.analysis import MAP_HOP, MAP_NPERSEG, RUNUP_HOP, RUNUP_NPERSEG, runup_views
from gearcore.diagnostics.runup import order_map, speed_from_angle, speed_map, spectrogram
from gearcore.diagnostics.signals import measure, shaft_angle



def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    r = gearcore.simulate(None, "full")  # warm-up (compiled kernel loaded)
    m = measure(r)
    x, fs = m.x, m.fs
    runup = r.period == 1
    f_max = 1.25 * max(r.meta["natural_frequencies_hz"])
    max_order = f_max / (r.meta["w_op"] / (2 * np.pi))

    def views():
        speed = speed_from_angle(r.t, shaft_angle(r, "pinion"))
        return runup_views(x, fs, r.t, speed, runup, max_order=max_order, f_max=f_max)

    out = views()
    speed = speed_from_angle(r.t, shaft_angle(r, "pinion"))
    xr, sr = x[runup], speed[runup]
    t_views = median_time(views, args.repeat)
    t_spec = median_time(lambda: spectrogram(x, fs, RUNUP_NPERSEG, RUNUP_HOP), args.repeat)
    t_spec_r = median_time(lambda: spectrogram(xr, fs, MAP_NPERSEG, MAP_HOP), args.repeat)
    spec_r = spectrogram(xr, fs, MAP_NPERSEG, MAP_HOP)
    edges = out["speed_edges"]
    t_order = median_time(lambda: order_map(xr, fs, sr, max_order, 0.25, edges, spec=spec_r), args.repeat)
    t_speed = median_time(lambda: speed_map(xr, fs, sr, f_max, edges, spec=spec_r), args.repeat)
    t_solve = median_time(lambda: gearcore.simulate(None, "full"), args.repeat)
    t_scipy = median_time(lambda: scipy.signal.spectrogram(x, fs, nperseg=RUNUP_NPERSEG,
                                                           noverlap=RUNUP_NPERSEG - RUNUP_HOP),
                          args.repeat)
    print(f"full run: {len(r):,} samples at {fs:.0f} Hz ({r.t[-1]:.2f} s), run-up {runup.sum():,} samples")
    print(f"spectrogram {out['spectrogram'].shape[0]} x {out['spectrogram'].shape[1]} (f x t), "
          f"order map {out['order_map'].shape} (order x speed), speed map {out['speed_map'].shape}")
    print(f"run-up views (speed from the shaft angle + spectrogram + order map + speed map): "
          f"median {t_views * 1e3:.1f} ms over {args.repeat}  (target <= 1000 ms: "
          f"{'met' if t_views <= 1.0 else 'NOT met'})")
    print(f"  spectrogram of the whole run (ShortTimeFFT, all {RUNUP_NPERSEG // 2 + 1} bins): "
          f"{t_spec * 1e3:.1f} ms")
    print(f"  the run-up's frames ({MAP_NPERSEG} samples, step {MAP_HOP}, {spec_r[2].shape[1]} frames): "
          f"{t_spec_r * 1e3:.1f} ms;  order map {t_order * 1e3:.1f} ms;  speed map {t_speed * 1e3:.1f} ms")
    print(f"baseline, same run: full-run solve {t_solve * 1e3:.1f} ms -> views / solve = "
          f"{t_views / t_solve:.2f};  scipy.signal.spectrogram {t_scipy * 1e3:.1f} ms -> "
          f"our spectrogram / scipy's = {t_spec / t_scipy:.2f}")


if __name__ == "__main__":
    main()
