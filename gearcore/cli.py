"""The ``gearcore`` command line.

    gearcore simulate [--params FILE.json] [--preset NAME] [--set NAME=VALUE]...
                      [--scenario steady|full] [--out FILE.npz|FILE.csv] [--summary]
                      [--max-seconds S]
    gearcore modes    [--params FILE.json] [--preset NAME] [--set NAME=VALUE]... [--json]
    gearcore presets  [--json]
    gearcore campbell [--params FILE.json] [--preset NAME] [--set NAME=VALUE]... [--orders K] [--json]
    gearcore fit      --measurement FILE --params GEARBOX.json [--baseline FILE]
                      [--channels accel=0,tach=1] [--scale S] [--rpm N] [--pulses-per-rev N]
                      [--tach-offset-teeth X] [--json]

Exit codes: 0 success, 2 bad input (one line naming the parameter and what is
allowed), 3 solver failure (with the reason).  A user's mistake never prints a
traceback.
"""

import argparse
import contextlib
import json
import math
import multiprocessing as mp
import os
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
import param

from .diagnostics import fit as F
from .diagnostics.analysis import cepstrum_view, envelope_view
from .diagnostics.indicators import diagnose
from .diagnostics.measurement import analyse, load_measurement
from .diagnostics.runup import campbell_crossings
from .model.figures import FIGURE_PRESETS
from .model.modal import modes
from .model.params import GearboxParams, PRESETS, _short, json_loads, parse_A, preset, presets
from .model.result import _jsonable
from .model.simulate import SimulationError, simulate
from .studies import lessons
from .studies.dataset import dataset, load_spec
from .studies.sweep import MAX_REVOLUTIONS, MAX_SWEEP_RUNS, _warm, default_start_method, sweep

EXIT_BAD_INPUT = 2
EXIT_SOLVER = 3


class BadInput(Exception):
    """A user's mistake on the command line (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise BadInput(message)


def _parse_value(name, text):
    """A --set value in the type its parameter takes."""
    if name not in GearboxParams.names():
        GearboxParams(**{name: None})  # raises the unknown-name message
    par = GearboxParams.param[name]
    if name == "faults":
        example = '[{"kind": "broken", "tooth": 3}]'
        try:
            return json_loads(text)
        except json.JSONDecodeError:
            raise BadInput(f"Parameter 'faults' must be a JSON list such as '{example}', "
                           f"not {_short(text)}.") from None
        except RecursionError:
            raise BadInput(f"Parameter 'faults' is nested too deeply; allowed: a JSON list of "
                           f"fault objects such as '{example}'.") from None
    if name == "A":
        return parse_A(text)
    try:
        return int(text) if isinstance(par, param.Integer) else float(text)
    except ValueError:
        if isinstance(par, param.Integer) and text.strip().lstrip("+-").isdigit():
            raise BadInput(f"Parameter '{name}' = {_short(text)} has more digits than an integer "
                           f"may have here (4300); allowed: {par._allowed()}.") from None
        par._validate(text)  # raises the message with the allowed range
        raise


def build_params(args):
    """GearboxParams from --preset, then --params, then each --set (later wins)."""
    values = {}
    if args.preset is not None:
        values.update(preset(args.preset).to_dict())
    if args.params is not None:
        values.update(GearboxParams.from_json(Path(args.params)).to_dict())
    for item in args.set or []:
        if "=" not in item:
            raise BadInput(f"--set expects NAME=VALUE, not {item!r}.")
        name, text = item.split("=", 1)
        name = name.strip()
        values[name] = _parse_value(name, text.strip())
    return GearboxParams(**values)


def _add_param_args(sp):
    sp.add_argument("--params", metavar="FILE.json", help="parameter file (JSON object name: value)")
    sp.add_argument("--preset", metavar="NAME", help="named parameter set: " + ", ".join(PRESETS))
    sp.add_argument("--set", metavar="NAME=VALUE", action="append",
                    help="change one parameter (repeatable)")


def make_parser():
    parser = _Parser(prog="gearcore", description="Bartelmus's torsional gearbox model.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sp = sub.add_parser("simulate", help="run a scenario; write signals or print a summary")
    _add_param_args(sp)
    sp.add_argument("--scenario", default=None, choices=["steady", "full"],
                    help="steady (default, or the preset's) or the full four-period run")
    sp.add_argument("--out", metavar="FILE", help="write the signals to FILE.npz or FILE.csv")
    sp.add_argument("--summary", action="store_true",
                    help="print meta and per-period min/max/rms of Kd, Da, Dv, Kd1, Ad as JSON")
    sp.add_argument("--max-seconds", type=float, default=60.0, metavar="S",
                    help="wall-time limit of the solve (default 60)")
    mp = sub.add_parser("modes", help="natural frequencies, mesh mode, T_n, resonance ratio")
    _add_param_args(mp)
    mp.add_argument("--json", action="store_true", help="print JSON")
    pp = sub.add_parser("presets", help="list the named parameter sets")
    pp.add_argument("--json", action="store_true", help="print JSON")
    # --- diagnose, sweep, dataset (gearcore.diagnostics.indicators, gearcore.studies.sweep,
    # gearcore.studies.dataset) ---
    dp = sub.add_parser("diagnose", help="condition indicators of the synchronous average of "
                                         "the measured-like housing signal")
    _add_param_args(dp)
    dp.add_argument("--revolutions", type=int, default=10, metavar="N",
                    help="revolutions summed (default 10)")
    dp.add_argument("--snr-db", type=float, default=20.0, metavar="X",
                    help="signal-to-noise ratio of the sensor noise in dB (default 20)")
    dp.add_argument("--seed", type=int, default=0, help="seed of the signal's random parts (default 0)")
    dp.add_argument("--shaft", choices=["pinion", "wheel"], default="pinion",
                    help="shaft to average over (default pinion)")
    dp.add_argument("--baseline", action="store_true",
                    help="also show the same gearbox without its faults")
    dp.add_argument("--json", action="store_true", help="print JSON")
    _add_analysis_parsers(sub, dp)  # --envelope, --cepstrum, --band; campbell
    wp = sub.add_parser("sweep", help="run a grid of parameter sets (and seeds) to a Parquet table")
    _add_param_args(wp)
    wp.add_argument("--grid", metavar="NAME=V1,V2,...", action="append", default=[],
                    help="values of one parameter (repeatable; also NAME=START:STOP:COUNT)")
    wp.add_argument("--seeds", type=int, default=1, metavar="N", help="Monte Carlo seeds per point")
    wp.add_argument("--scenario", choices=["steady", "full"], default="steady")
    wp.add_argument("--dask", metavar="ADDRESS", help="run on a Dask scheduler, or 'local'")
    wp.add_argument("--workers", type=int, default=None, metavar="N",
                    help="local processes or LocalCluster workers (default: the cores)")
    wp.add_argument("--revolutions", type=int, default=None, metavar="N",
                    help="revolutions summed for the indicators (default: all recorded)")
    wp.add_argument("--snr-db", type=float, default=20.0, metavar="X",
                    help="sensor noise of the measured-like signal in dB (default 20)")
    wp.add_argument("--no-indicators", action="store_true", help="leave out the indicators")
    wp.add_argument("--no-resume", action="store_true", help="run every point again")
    wp.add_argument("--quiet", action="store_true", help="no progress bar")
    wp.add_argument("--out", metavar="FILE.parquet", required=True, help="table to write")
    tp = sub.add_parser("dataset", help="labelled synthetic fault dataset from a JSON spec")
    tp.add_argument("--spec", metavar="FILE.json", required=True, help="the dataset spec")
    tp.add_argument("--out", metavar="DIR", required=True, help="folder to write")
    tp.add_argument("--dask", metavar="ADDRESS", help="run on a Dask scheduler, or 'local'")
    tp.add_argument("--workers", type=int, default=None, metavar="N",
                    help="local processes or LocalCluster workers (default: the cores)")
    tp.add_argument("--no-resume", action="store_true", help="draw every example again")
    tp.add_argument("--quiet", action="store_true", help="no progress bar")
    # --- end diagnose, sweep, dataset ---
    # --- render (the paper's figures as PNG; gearcore.studies.render, gearcore.studies.paper) ---
    rp = sub.add_parser("render", help="draw a figure preset's panels (the paper's figures) as PNG")
    rp.add_argument("--preset", metavar="NAME",
                    help="figure preset to draw (see 'gearcore presets'): fig2 ... fig17")
    rp.add_argument("--all", action="store_true", help="draw every figure preset into --out-dir")
    rp.add_argument("--out", metavar="FILE.png", help="PNG file to write (with --preset)")
    rp.add_argument("--out-dir", metavar="DIR", default="assets/gallery",
                    help="folder for --all, one NAME.png per preset (default assets/gallery)")
    rp.add_argument("--width", type=int, default=1100, metavar="PX",
                    help="width of the image in pixels (default 1100)")
    # --- end render ---
    _add_fit_parser(sub)  # fit (gearcore.diagnostics.measurement, gearcore.diagnostics.fit)
    # --- lessons (gearcore.studies.lessons) ---
    lp = sub.add_parser("lessons", help="list the dashboard's lessons, or check a lessons file")
    lp.add_argument("--check", metavar="FILE", help="check a lessons file (YAML, docs/lessons.md): "
                                                    "each mistake with its line; exit 2 on any")
    # --- end lessons ---
    return parser


def _cmd_simulate(args, out):
    p = build_params(args)
    scenario = args.scenario
    if scenario is None:
        scenario = PRESETS[args.preset]["scenario"] if args.preset else "steady"
    if args.out is not None:
        suffix = Path(args.out).suffix.lower()
        if suffix not in (".npz", ".csv"):
            raise BadInput(f"--out must end in .npz or .csv, not {args.out!r}.")
    if not (args.max_seconds > 0 and math.isfinite(args.max_seconds)):
        raise BadInput(f"--max-seconds must be a positive number of seconds, not {args.max_seconds!r}.")
    result = simulate(p, scenario, max_seconds=args.max_seconds)
    if args.out is not None:
        try:
            if Path(args.out).suffix.lower() == ".npz":
                result.to_npz(args.out)
            else:
                result.to_csv(args.out)
        except OSError as exc:
            raise BadInput(f"--out {args.out!r} cannot be written: {exc.strerror}.") from None
    if args.summary or args.out is None:
        doc = {"meta": _jsonable(result.meta), "periods": result.summary()}
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        out.write(f"wrote {len(result)} samples to {args.out}\n")


def _cmd_modes(args, out):
    m = modes(build_params(args))
    if args.json:
        out.write(json.dumps(m.to_dict(), indent=2) + "\n")
        return
    out.write("mode  frequency [Hz]  mesh strain energy share\n")
    for k, (fr, sh) in enumerate(zip(m.frequencies_hz, m.mesh_energy_share)):
        mark = "  <- mesh mode" if k == m.mesh_mode else ""
        out.write(f"{k:4d}  {fr:14.2f}  {sh:8.3f}{mark}\n")
    out.write(f"f_n = {m.f_n:.2f} Hz, T_n = {m.T_n * 1e3:.4f} ms, mesh frequency "
              f"{m.f_mesh:.2f} Hz, resonance ratio N = {m.N:.4f}\n")


def _cmd_presets(args, out):
    if args.json:
        out.write(json.dumps({name: {"doc": PRESETS[name]["doc"], "scenario": PRESETS[name]["scenario"],
                                     "params": PRESETS[name]["params"]} for name in PRESETS},
                             indent=2) + "\n")
        return
    width = max(len(n) for n in PRESETS)
    for name, doc in presets().items():
        out.write(f"{name:<{width}}  {doc}\n")


# --- diagnose, sweep, dataset ------------------------------------------------

def _cmd_diagnose(args, out):
    if not 1 <= args.revolutions <= MAX_REVOLUTIONS:
        raise BadInput(f"--revolutions = {args.revolutions}; allowed: an integer from 1 to "
                       f"{MAX_REVOLUTIONS}.")
    _check_number("--snr-db", args.snr_db)
    if not 0 <= args.seed < 2**63:
        raise BadInput(f"--seed = {args.seed}; allowed: an integer from 0 to 2**63 - 1.")
    d = diagnose(build_params(args), revolutions=args.revolutions, snr_db=args.snr_db,
                 seed=args.seed, shaft=args.shaft, baseline=args.baseline)
    if args.json:
        doc = {"revolutions": args.revolutions, "snr_db": args.snr_db, "seed": args.seed,
               "shaft": args.shaft, "N": d.result.meta["N"], "indicators": d.indicators}
        if d.baseline is not None:
            doc["baseline"] = d.baseline
        doc.update(_analysis_doc(d, args))
        out.write(json.dumps(_jsonable(doc), indent=2) + "\n")
        return
    out.write(f"synchronous average of the {args.shaft} over {args.revolutions} revolutions, "
              f"SNR {args.snr_db:g} dB, seed {args.seed}\n")
    out.write(f"{'indicator':<16}{'value':>12}" + (f"{'healthy':>12}" if d.baseline else "") + "\n")
    extra = _analysis_doc(d, args)
    for name, value, base in d.table():
        line = f"{name:<16}{value:>12.4g}"
        if base is not None:
            line += f"{base:>12.4g}"
        out.write(line + f"  {extra['status'][name]}\n")
    _write_analysis(extra, out)


# --- the analyst's views: diagnose --envelope --cepstrum, campbell -------------

def _add_analysis_parsers(sub, dp):
    """diagnose's --envelope, --cepstrum and --band; the campbell subcommand."""
    dp.add_argument("--envelope", action="store_true",
                    help="also the envelope spectrum of the housing signal (band: --band, "
                         "else the fast kurtogram's)")
    dp.add_argument("--band", metavar="LO:HI", default=None,
                    help="band demodulated by --envelope in Hz (default: chosen by the kurtogram)")
    dp.add_argument("--cepstrum", action="store_true",
                    help="also the real cepstrum of the housing signal, rahmonics of both shafts")
    cp = sub.add_parser("campbell", help="where the mesh harmonics cross the natural frequencies "
                                         "below the operating speed")
    _add_param_args(cp)
    cp.add_argument("--orders", type=int, default=10, metavar="K",
                    help="mesh harmonics k = 1..K (default 10)")
    cp.add_argument("--json", action="store_true", help="print JSON")


def _band(text):
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise BadInput(f"--band expects LO:HI in Hz such as 1500:3500, not {text!r}.") from None
    return lo, hi


def _analysis_doc(d, args):
    """The limits, their status, and (if asked) the envelope and cepstrum of a diagnosis."""

    doc = {"limits": d.limits(), "status": d.status()}
    m = d.measurement
    if args.band is not None and not args.envelope:
        raise BadInput("--band goes with --envelope.")
    if args.envelope:
        band = None if args.band is None else _band(args.band)
        if band is not None and not 0 <= band[0] < band[1] <= m.fs / 2:
            raise BadInput(f"--band {args.band}: allowed 0 <= LO < HI <= fs/2 = {m.fs / 2:g} Hz.")
        e = envelope_view(m.x, m.fs, m.shaft_hz["pinion"], band=band)
        doc["envelope"] = {"band_hz": e["band_hz"], "band_from": e["band_from"],
                           "kurtosis": e["kurtosis"], "orders_of": "pinion",
                           "peaks": e["peaks"]}
    if args.cepstrum:
        c = cepstrum_view(m.x, m.fs, m.shaft_hz)
        doc["cepstrum"] = {"record_s": float(m.x.size / m.fs), "rahmonics": c["rahmonics"]}
    return doc


def _write_analysis(doc, out):
    """The envelope and cepstrum parts of `_analysis_doc` as text."""
    e = doc.get("envelope")
    if e is not None:
        src = (f"kurtogram, spectral kurtosis {e['kurtosis']:.3g}" if e["band_from"] == "kurtogram"
               else "given")
        out.write(f"envelope of {e['band_hz'][0]:.0f}-{e['band_hz'][1]:.0f} Hz ({src}); "
                  "strongest lines:\n")
        for pk in e["peaks"]:
            out.write(f"  {pk['frequency_hz']:9.2f} Hz  pinion order {pk['order']:7.3f}  "
                      f"amplitude {pk['amplitude']:.4g}\n")
    c = doc.get("cepstrum")
    if c is not None:
        out.write(f"cepstrum of {c['record_s']:.3f} s; rahmonics (revolutions of the shaft: value):\n")
        for shaft, rows in c["rahmonics"].items():
            out.write(f"  {shaft:<7}" + "  ".join(f"{r['revolutions']:.2f}: {r['value']:.4f}"
                                                 for r in rows) + "\n")


def _cmd_campbell(args, out):
    """gearcore campbell: mesh-harmonic crossings of the natural frequencies (gearcore.diagnostics.runup)."""

    if not 1 <= args.orders <= 1000:
        raise BadInput(f"--orders must be an integer 1 to 1000, not {args.orders}.")
    p = build_params(args)
    m = modes(p)
    speed_op = m.w_op / (2 * math.pi)
    cross = campbell_crossings(m.frequencies_hz, p.z1, args.orders, speed_op)
    if args.json:
        doc = {"z1": p.z1, "orders": args.orders, "operating_speed_hz": speed_op,
               "operating_speed_rpm": 60 * speed_op, "natural_frequencies_hz": m.frequencies_hz,
               "mesh_mode": m.mesh_mode, "speed_of": "pinion", "crossings": cross}
        out.write(json.dumps(_jsonable(doc), indent=2) + "\n")
        return
    out.write(f"mesh harmonics k*z1*f of the pinion (z1 = {p.z1}) against the natural frequencies, "
              f"below the operating speed {speed_op:.3f} rev/s ({60 * speed_op:.1f} rpm)\n")
    out.write(f"{'mode':>4}  {'k':>3}  {'speed [rev/s]':>13}  {'speed [rpm]':>11}  {'f [Hz]':>9}\n")
    for c in cross:
        mark = "  <- mesh mode" if c["mode"] == m.mesh_mode else ""
        out.write(f"{c['mode']:>4}  {c['harmonic']:>3}  {c['speed_hz']:>13.4f}  "
                  f"{c['speed_rpm']:>11.2f}  {c['frequency_hz']:>9.2f}{mark}\n")

# --- end of the analyst's views ------------------------------------------------


def _grid_values(item):
    if "=" not in item:
        raise BadInput(f"--grid expects NAME=V1,V2,..., not {_short(item)}.")
    name, text = (part.strip() for part in item.split("=", 1))
    if name == "faults":
        raise BadInput("--grid cannot vary 'faults' (its JSON holds commas); use gearcore.studies.sweep "
                       "with points=[...] from Python.")
    if text.count(":") == 2:
        a, b, n = text.split(":")
        try:
            a, b, n = float(a), float(b), int(n)
        except ValueError:
            raise BadInput(f"--grid {name}=START:STOP:COUNT needs numbers, not {_short(text)}.") \
                from None
        if not (math.isfinite(a) and math.isfinite(b)) or not 1 <= n <= MAX_SWEEP_RUNS:
            raise BadInput(f"--grid {name}=START:STOP:COUNT = {_short(text)}; allowed: finite "
                           f"START and STOP, COUNT from 1 to {MAX_SWEEP_RUNS:,}.")
        values = np.linspace(a, b, n)
        return name, [_parse_value(name, repr(float(v))) if not isinstance(
            GearboxParams.param[name].default, int) else _parse_value(name, str(int(round(v))))
            for v in values]
    if text.count(",") >= MAX_SWEEP_RUNS:
        raise BadInput(f"--grid {name} lists more than {MAX_SWEEP_RUNS:,} values.")
    return name, [_parse_value(name, v.strip()) for v in text.split(",") if v.strip()]


def _check_out_file(out, suffix):
    """--out names a file that can be written (checked before any run)."""

    path = Path(out)
    if not str(out).lower().endswith(suffix):
        raise BadInput(f"--out must end in {suffix}, not {_short(str(out))}.")
    if path.exists() and not path.is_file():
        raise BadInput(f"--out {_short(str(out))} is not a file; allowed: a {suffix} file to write.")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        what = "is not a folder" if parent.exists() else "does not exist"
        raise BadInput(f"--out {_short(str(out))}: the folder {_short(str(parent))} {what}.")
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=".gearcore-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise BadInput(f"--out {_short(str(out))} cannot be written: {exc.strerror}.") from None


def _check_number(option, value, lo=None, integer=False, allow_none=False):
    if value is None and allow_none:
        return
    what = "an integer" if integer else "a finite number"
    if value is None or not math.isfinite(value) or (lo is not None and value < lo):
        bound = f" >= {lo:g}" if lo is not None else ""
        raise BadInput(f"{option} = {value!r}; allowed: {what}{bound}.")


def _cmd_sweep(args, out):
    # every option checked before the first run
    base = build_params(args)
    grid = dict(_grid_values(item) for item in args.grid)
    _check_out_file(args.out, ".parquet")
    if not 1 <= args.seeds <= MAX_SWEEP_RUNS:
        raise BadInput(f"--seeds = {args.seeds}; allowed: an integer from 1 to {MAX_SWEEP_RUNS:,}.")
    _check_number("--snr-db", args.snr_db)
    if args.revolutions is not None and not 1 <= args.revolutions <= MAX_REVOLUTIONS:
        raise BadInput(f"--revolutions = {args.revolutions}; allowed: an integer from 1 to "
                       f"{MAX_REVOLUTIONS}.")
    _check_workers(args.workers)
    signal = {"snr_db": args.snr_db, "revolutions": args.revolutions}
    try:
        table = sweep(grid, base=base, seeds=args.seeds, scenario=args.scenario,
                      indicators=not args.no_indicators, signal=signal, out=args.out,
                      resume=not args.no_resume, workers=args.workers, dask=args.dask,
                      progress=not args.quiet)
    except OSError as exc:
        raise BadInput(f"--out {_short(str(args.out))} cannot be written: "
                       f"{exc.strerror or exc}.") from None
    varied = [c for c in table.column_names if c in grid or c == "seed"]
    shown = varied + [c for c in ("N", "Kd_max", "Da_rms", "fm4", "na4") if c in table.column_names]
    out.write(f"wrote {table.num_rows} rows to {args.out}\n")
    out.write("".join(f"{c:>12}" for c in shown) + "\n")
    cols = {c: table.column(c).to_pylist() for c in shown}
    for i in range(min(table.num_rows, 40)):
        out.write("".join(f"{cols[c][i]:>12.5g}" if isinstance(cols[c][i], float)
                          else f"{cols[c][i]!s:>12}" for c in shown) + "\n")
    if table.num_rows > 40:
        out.write(f"... {table.num_rows - 40} more rows\n")
    bad = [s for s in table.column("status").to_pylist() if s != "ok"]
    if bad:
        out.write(f"{len(bad)} row(s) not ok, first: {bad[0]}\n")


def _check_workers(workers):
    if workers is not None and not 0 <= workers <= 1024:
        raise BadInput(f"--workers = {workers}; allowed: an integer from 0 to 1024 "
                       "(0 runs in this process).")


def _cmd_dataset(args, out):
    spec = load_spec(Path(args.spec))  # read and checked (size, type, nesting) before any run
    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise BadInput(f"--out {_short(args.out)} is a file; allowed: a folder to write the "
                       "dataset into (new or existing).")
    _check_workers(args.workers)
    try:
        table = dataset(spec, args.out, workers=args.workers, dask=args.dask,
                        resume=not args.no_resume, progress=not args.quiet)
    except OSError as exc:
        raise BadInput(f"--out {_short(args.out)} cannot be written: {exc.strerror or exc}.") \
            from None
    labels = Counter(table.column("label").to_pylist())
    out.write(f"wrote {table.num_rows} examples to {Path(args.out) / 'dataset.parquet'}\n")
    for label, n in sorted(labels.items()):
        out.write(f"  {label:<10}{n:>6}\n")
    bad = [s for s in table.column("status").to_pylist() if s != "ok"]
    if bad:
        out.write(f"{len(bad)} example(s) not ok, first: {bad[0]}\n")

# --- end diagnose, sweep, dataset --------------------------------------------


# --- render ------------------------------------------------------------------

def _cmd_render(args, out):
    """gearcore render: a figure preset's panels as PNG (gearcore.studies.render)."""

    if args.all == (args.preset is not None):
        raise BadInput("render needs either --preset NAME (with --out FILE.png) or --all "
                       "(with --out-dir DIR).")
    if not 300 <= args.width <= 4000:
        raise BadInput(f"--width must be 300 to 4000 pixels, not {args.width!r}.")
    if args.preset is not None:
        try:  # the figures beyond the paper's (render needs bokeh, an optional dependency)
            from .studies.render import EXTRA_FIGURES
        except ImportError:
            EXTRA_FIGURES = {}
        if args.preset not in FIGURE_PRESETS and args.preset not in EXTRA_FIGURES:
            raise BadInput(f"--preset {args.preset!r} is not a figure preset; allowed: "
                           + ", ".join([*FIGURE_PRESETS, *EXTRA_FIGURES]) + ".")
        if args.out is None or Path(args.out).suffix.lower() != ".png":
            raise BadInput(f"--out must name a .png file, not {args.out!r}.")
        if not Path(args.out).resolve().parent.is_dir():
            raise BadInput(f"--out {args.out!r}: the folder {str(Path(args.out).parent)!r} "
                           "does not exist.")
    elif args.out is not None:
        raise BadInput("--out goes with --preset; use --out-dir with --all.")
    try:
        from .studies import render
        import selenium  # noqa: F401  (the PNG export drives Chromium through it)
    except ImportError as exc:
        raise BadInput(f"render needs bokeh and selenium ({exc.name} is missing): "
                       "pip install 'gearcore-lab[app]' selenium.") from None
    from selenium.common.exceptions import WebDriverException

    try:
        if args.preset is not None:
            path = render.render_preset(args.preset, args.out, width=args.width)
            out.write(f"wrote {path}\n")
        else:
            render.render_all(args.out_dir, width=args.width,
                              progress=lambda name, path: out.write(f"wrote {path}\n"))
    except SimulationError:
        raise
    except (RuntimeError, WebDriverException) as exc:  # no Chromium, or the export failed
        lines = str(exc).strip().splitlines() or [type(exc).__name__]
        raise BadInput(f"PNG export failed: {lines[0]}") from None
    except OSError as exc:
        raise BadInput(f"cannot write the PNG: {exc}.") from None


# --- end render --------------------------------------------------------------


# --- fit (a measurement meets the model) -------------------------------------

def _add_fit_parser(sub):
    fp = sub.add_parser("fit", help="read a measured record, average it on the tach and find the "
                                    "fault (kind, tooth, severity) that explains it")
    fp.add_argument("--measurement", metavar="FILE", required=True,
                    help="the record: .wav, .csv, .npz, .parquet, .uff/.unv (UFF 58)")
    fp.add_argument("--params", metavar="GEARBOX.json", required=True,
                    help="the known design and operation, without faults")
    fp.add_argument("--baseline", metavar="FILE", help="a record of the same gearbox in good condition")
    fp.add_argument("--channels", metavar="accel=I,tach=J", default=None,
                    help="channels by index or name (default accel=0, tach=1 if present)")
    fp.add_argument("--scale", type=float, default=1.0, metavar="S",
                    help="factor from the file's unit to m/s^2 (default 1)")
    fp.add_argument("--rpm", type=float, default=None, metavar="N",
                    help="pinion speed when there is no tach channel [rpm]")
    fp.add_argument("--pulses-per-rev", type=int, default=1, metavar="N",
                    help="tach edges per pinion revolution (default 1)")
    fp.add_argument("--tach-offset-teeth", type=float, default=0.0, metavar="X",
                    help="the tach edge marks pinion tooth X entering mesh (default 0)")
    fp.add_argument("--tach-threshold", type=float, default=None, metavar="V",
                    help="level of the tach's rising edge (default: mid-range)")
    fp.add_argument("--fs", type=float, default=None, metavar="HZ",
                    help="sampling rate of a file without a time column [Hz]")
    fp.add_argument("--alpha", type=float, default=None, metavar="A",
                    help="false-alarm rate per record of the healthy verdict (default 0.001)")
    fp.add_argument("--workers", type=int, default=2, metavar="N",
                    help="solver processes (default 2; 0: in this process)")
    fp.add_argument("--json", action="store_true", help="print one JSON object")


def _cmd_fit(args, out):
    err = sys.stderr
    if not 0 <= args.workers <= 64:
        raise BadInput(f"--workers must be 0 to 64, not {args.workers}.")
    alpha = F.DEFAULT_ALPHA if args.alpha is None else float(args.alpha)
    p = F.check_params(GearboxParams.from_json(Path(args.params)))
    z1 = int(p["z1"])
    opts = dict(channels=args.channels, scale=args.scale, rpm=args.rpm,
                pulses_per_rev=args.pulses_per_rev, fs=args.fs, tach_threshold=args.tach_threshold)
    t0 = time.perf_counter()
    measured = analyse(load_measurement(args.measurement, **opts), z1, args.tach_offset_teeth)
    base = None
    if args.baseline is not None:
        base = analyse(load_measurement(args.baseline, **opts), z1, args.tach_offset_teeth)
    err.write(f"fit: {measured.revolutions} revolutions averaged at {measured.speed_rpm:.1f} rpm\n")
    n_model = F.model_speed_rpm(p)
    if abs(measured.speed_rpm / n_model - 1) > 0.03:
        err.write(f"fit: warning: the record turns at {measured.speed_rpm:.1f} rpm, the model at "
                  f"{n_model:.1f} rpm; the comparison is in orders at the model's operating point\n")

    def progress(stage, done, total):
        bar = "#" * int(30 * done / max(total, 1))
        err.write(f"\rfit: {stage:<8} [{bar:<30}] {done}/{total}  {time.perf_counter() - t0:5.1f} s")
        if done >= total:
            err.write("\n")
        err.flush()

    try:
        if args.workers == 0:
            res = F.fit_record(measured, p, base, alpha=alpha, progress=progress)
        else:
            ctx = mp.get_context(default_start_method())
            with ProcessPoolExecutor(args.workers, mp_context=ctx, initializer=_warm) as ex:
                def map_fn(fn, jobs):
                    return ex.map(fn, *zip(*jobs))

                res = F.fit_record(measured, p, base, alpha=alpha, map_fn=map_fn, progress=progress,
                                   chunks=4 * args.workers)
    except BrokenProcessPool:
        raise SimulationError("worker died", math.nan, "a solver process stopped") from None
    if args.json:
        out.write(json.dumps(_jsonable(res.to_json())) + "\n")
        return
    u = res.uncertainty
    out.write(f"record: {measured.revolutions} revolutions at {res.speed_rpm:.1f} rpm, noise left in "
              f"the average {measured.noise_rms:.3g} m/s^2 rms\n")
    out.write(f"teeth numbered as docs/model.md 3: the tach edge marks pinion tooth "
              f"{args.tach_offset_teeth:g} entering mesh"
              + (" (no tach: numbering from the record's first sample, arbitrary)\n"
                 if args.rpm is not None else "\n"))
    out.write(f"path: {u['path']}; certainty {u['certainty']}\n")
    ind = measured.indicators
    out.write("indicators of the average: " + ", ".join(
        f"{k} {ind[k]:.3g}" for k in ("rms", "kurtosis", "fm0", "fm4", "m6a", "m8a", "na4",
                                       "energy_ratio")) + "\n")
    top = np.argsort(measured.tooth_energy)[::-1][:3]
    out.write("difference-signal energy, largest shares: " + ", ".join(
        f"tooth {int(k)} {100 * measured.tooth_energy[k]:.0f} %" for k in top) + "\n")
    est = ", ".join(f"{k} = {v:.3g}" for k, v in res.estimates.items())
    sd = u.get("factor_sd", u.get("depth_um_sd"))
    verdict = res.verdict if res.tooth is None else f"{res.verdict} tooth {res.tooth}"
    out.write(f"verdict: {verdict}" + (f" ({est}" + (f" +- {sd:.2g}" if sd and math.isfinite(sd)
                                                      else "") + ")" if est else "") + "\n")
    out.write(f"test: LR = {u['lr_statistic']:.4g} against {u['threshold']:.4g} (false-alarm rate "
              f"{u['alpha']:g} per record), p = {u['p_value']:.3g}\n")
    out.write("ranking (chi-square explained):\n")
    for r in res.ranking[:8]:
        out.write(f"  {r['kind']:<8} tooth {r['tooth']:>3}  {r['score']:12.4g}\n")

# --- end fit -----------------------------------------------------------------


# --- lessons ------------------------------------------------------------------
class _LessonsRefused(Exception):
    """A lessons file with mistakes: ``args[0]`` the lines to print (exit code 2)."""


def _cmd_lessons(args, out):
    if args.check is None:
        ls = lessons.default_lessons()
        for lesson in ls:
            ask = "  (asks)" if lesson["task"] else ""
            out.write(f"{lesson['id']:<10} {lesson['title']}: {lesson['caption'][:60]}{ask}\n")
        return
    problems = lessons.check_file(args.check)
    if problems:
        lines = [f"{args.check}:{p.line}: {p.message}" for p in problems]
        lines.append(f"{args.check}: {len(problems)} mistake{'s' * (len(problems) != 1)}; "
                     "the file was not accepted.")
        raise _LessonsRefused(lines)
    ls = lessons.load_file(args.check)
    tasks = sum(1 for lesson in ls if lesson["task"])
    out.write(f"{args.check}: {len(ls)} lessons, {tasks} with a task; no mistakes.\n")

# --- end lessons ---------------------------------------------------------------


def main(argv=None, out=None, err=None):
    """Entry point of the ``gearcore`` command; returns the exit code."""

    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    try:
        with contextlib.redirect_stdout(out):
            args = make_parser().parse_args(argv)
        {"simulate": _cmd_simulate, "modes": _cmd_modes, "presets": _cmd_presets,
         "diagnose": _cmd_diagnose, "sweep": _cmd_sweep, "dataset": _cmd_dataset,  # diagnostics
         "render": _cmd_render,  # render
         "campbell": _cmd_campbell,  # the analyst's views
         "fit": _cmd_fit,  # fit
         "lessons": _cmd_lessons,  # lessons
         }[args.command](args, out)
    except (BadInput, ValueError) as exc:
        # the library names its arguments; on the command line they are options
        text = _one_line(exc).replace("Parameter 'dask' =", "--dask")
        err.write(f"gearcore: error: {text}\n")
        return EXIT_BAD_INPUT
    except _LessonsRefused as exc:
        err.write("".join(line + "\n" for line in exc.args[0]))
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        err.write(f"gearcore: solver failure: {_one_line(exc)}\n")
        return EXIT_SOLVER
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except RecursionError:
        err.write("gearcore: error: an input is nested too deeply.\n")
        return EXIT_BAD_INPUT
    except MemoryError:
        err.write("gearcore: error: the run needs more memory than this machine has; lower "
                  "the samples (samples_per_mesh, show_mesh, the period durations), the "
                  "revolutions or the number of runs.\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        err.write("gearcore: interrupted.\n")
        return 130
    except OSError as exc:  # a file or folder the command could not use
        err.write(f"gearcore: error: {exc.strerror or exc}"
                  f"{' (' + str(exc.filename) + ')' if exc.filename else ''}.\n")
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - a defect: one line, not a traceback
        err.write(f"gearcore: internal error: {type(exc).__name__}: {_one_line(exc)} "
                  "(please report it with the command line).\n")
        return 1
    return 0


def _one_line(exc):
    """A message on one line (a message quoting the user's text may hold line breaks)."""
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
