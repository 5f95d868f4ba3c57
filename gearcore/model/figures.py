"""The figures of Bartelmus's paper as data: a parameter set and the panels to draw for each.

W. Bartelmus, "Transformation of gear inter-teeth forces into acceleration and
velocity".  This module holds data only and imports nothing, so that any module
(the parameter declaration, the claims, the lessons, the dashboard) may read it.
`gearcore.model.params.PRESETS` lists these entries after its own presets; the measures
of the paper's claims are in `gearcore.studies.paper`, the lessons about each figure in
gearcore/studies/data/lessons.yaml (`gearcore.studies.lessons`).

Each entry of `FIGURE_PRESETS`:

``doc``
    One line (what ``gearcore presets`` lists).
``scenario``
    ``"steady"`` or ``"full"``: the run the figure needs.
``params``
    Changes from the default parameter set (docs/model.md section 13).
``figure``, ``caption``
    The paper's figure ("Fig. 9") and our short caption of it.
``panels``
    What the figure shows, top to bottom: a list of
    ``{"signal", "period", "window", "window_unit", "label"}`` where
    ``signal`` is one of Kd, Da, Dv, Kd1, Ad (or ``"Er"``, the tooth error
    function of the samples shown, for the paper's error-function panels);
    ``period`` 1-4 or None (the whole run); ``window`` ``[t0, t1]`` or None
    (all samples of the period); ``window_unit`` ``"T"`` (absolute time in
    nominal mesh periods, t/T) or ``"s"`` (seconds from the start of the run).
``reference`` (optional)
    ``{"label", "params"}``: a second run drawn in grey behind the first, the
    preset's parameters with ``params`` changed and with the first run's
    constant A (so that A_d compares); the fault figures use the healthy gear
    (``HEALTHY``), Fig. 11 the gear without tooth errors.
``variants`` (optional, fig12)
    Runs drawn one after the other: ``{"label", "params", "panels"}``, each
    ``params`` applied on top of the preset's own.
``sweep`` (optional, fig5)
    ``{"param", "values", "unit", "modes": [{"label", "params", "sign"}], "overrides"}``:
    the peak of K_d in a steady run for every value of ``param`` times
    ``sign``, for each error mode.
"""

__all__ = ["FIGURE_PRESETS", "FAULTY_TOOTH", "FAULT_WINDOW_T", "HEALTHY", "FIXED_A",
           "DEFAULT_MESH_PERIOD_S", "figure_names"]

#: The pinion tooth that carries the local fault of Figs. 13-17.  The steady run
#: starts recording at t = 50 T with tooth 10 in mesh, so tooth 5 is in mesh
#: from t = 65 T (and again at 85 T and 105 T).
FAULTY_TOOTH = 5
#: The window of the fault figures: one pinion revolution, the faulty tooth
#: meshing in its sixth mesh period. [T]
FAULT_WINDOW_T = [60.0, 80.0]

#: The constant A of A_d [N m] in the fault figures, shared by the faulty and the healthy
#: run of a figure (and fig12's three r), so that their A_d compare: the paper's A is one
#: constant that keeps A_d positive.  Each is the A = "auto" of the figure's runs at
#: C_s = 0 (1.05 times the largest -Da*r1), rounded up: fig12 61.1, fig13 76.0, fig14
#: 279.7, fig15 584.0, fig16 5563.1, fig17 268.7 N m (the healthy gear alone: 52.3 N m).
FIXED_A = {"fig12": 65.0, "fig13": 80.0, "fig14": 300.0, "fig15": 600.0, "fig16": 6000.0,
           "fig17": 300.0}

#: The reference of the fault figures: the same gear without its faults.
HEALTHY = {"label": "healthy gear", "params": {"faults": []}}

_ZOOM_STEADY = [50.0, 53.0]  # three mesh periods right after settling [T]
#: Nominal mesh period T of the default drive (20 pinion teeth at the rated 980 rpm). [s]
#: A number here because this module imports nothing; tests/test_paper_claims.py checks
#: it against `gearcore.model.geometry.mesh_period` of the default parameters.
DEFAULT_MESH_PERIOD_S = 3.0612244897959182e-3
_P4_ZOOM_S = [3.0, 3.0 + 3 * DEFAULT_MESH_PERIOD_S]  # three mesh periods late in period 4 [s]


def _panel(signal, label, period=None, window=None, unit=None):
    return {"signal": signal, "period": period, "window": window,
            "window_unit": unit if window is not None else None, "label": label}


def _fault_panels(signals, labels):
    return [_panel(s, lab, 4, FAULT_WINDOW_T, "T") for s, lab in zip(signals, labels)]


FIGURE_PRESETS = {
    "fig2": {
        "doc": "Fig. 2: K_d in a run well under resonance (N = 0.14), the default drive.",
        "scenario": "steady",
        "params": {},
        "figure": "Fig. 2",
        "caption": "Dynamic factor over three mesh periods of a drive running far below "
                   "its mesh resonance.",
        "panels": [_panel("Kd", "K_d", 4, _ZOOM_STEADY, "T")],
    },
    "fig3": {
        "doc": "Fig. 3: K_d at resonance (N = 1.00): 5880 rpm and 30 % softer teeth.",
        "scenario": "steady",
        "params": {"n_sync_rpm": 6000.0, "n_rated_rpm": 5880.0, "C": 1.4e9},
        "figure": "Fig. 3",
        "caption": "Dynamic factor when the mesh frequency meets the mesh mode: one tall peak "
                   "in every mesh period.",
        "panels": [_panel("Kd", "K_d", 4, _ZOOM_STEADY, "T"),
                   _panel("Da", "Δa", 4, _ZOOM_STEADY, "T")],
    },
    "fig4": {
        "doc": "Fig. 4: unstable run from large, steep tooth errors (0.1; 80; 0): the teeth part.",
        "scenario": "steady",
        "params": {"a_e": 0.1, "e1_um": 80.0},
        "figure": "Fig. 4",
        "caption": "A run made unstable by tooth errors: the force drops to zero once per mesh "
                   "period and rings at the natural period.",
        "panels": [_panel("Kd", "K_d", 4, _ZOOM_STEADY, "T"),
                   _panel("Da", "Δa", 4, _ZOOM_STEADY, "T")],
    },
    "fig5": {
        "doc": "Fig. 5: peak K_d against the tooth error e for the modes (0.1; e; 0), (0.5; ±e; 0).",
        "scenario": "steady",
        "params": {},
        "figure": "Fig. 5",
        "caption": "Largest dynamic factor in steady running as the tooth error grows, for "
                   "three error modes.",
        "panels": [_panel("Kd", "max K_d", 4)],
        "sweep": {
            "param": "e1_um",
            "values": [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0],
            "unit": "µm",
            "modes": [
                {"label": "(0.1; e; 0)", "params": {"a_e": 0.1}, "sign": 1.0},
                {"label": "(0.5; e; 0)", "params": {"a_e": 0.5}, "sign": 1.0},
                {"label": "(0.5; -e; 0)", "params": {"a_e": 0.5}, "sign": -1.0},
            ],
            "overrides": {"show_mesh": 20},
        },
    },
    "fig9": {
        "doc": "Fig. 9: full four-period run, error mode (0.5; 10; 0), coupling damping C_s = 50.",
        "scenario": "full",
        "params": {},
        "figure": "Fig. 9",
        "caption": "Run-up, free rotation, rising load and constant load of the default drive "
                   "with a damped coupling: the whole run, then period 4 and period 1 zoomed.",
        "panels": [
            _panel("Kd", "(a) K_d, four periods"),
            _panel("Da", "(b) Δa, four periods"),
            _panel("Kd", "(c) K_d, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Da", "(d) Δa, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Dv", "(e) Δv, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Kd", "(f) K_d, period 1", 1, [0.200, 0.215], "s"),
            _panel("Da", "(g) Δa, period 1", 1, [0.200, 0.215], "s"),
        ],
    },
    "fig10": {
        "doc": "Fig. 10: the run of Fig. 9 with an undamped coupling (C_s = 0).",
        "scenario": "full",
        "params": {"C_s": 0.0},
        "figure": "Fig. 10",
        "caption": "The same run as Fig. 9 with no damping in the coupling.",
        "panels": [
            _panel("Kd", "(a) K_d, four periods"),
            _panel("Kd", "(b) K_d, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Da", "(c) Δa, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Dv", "(d) Δv, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Kd", "(e) K_d, period 1", 1, [0.185, 0.215], "s"),
            _panel("Da", "(f) Δa, period 1", 1, [0.185, 0.215], "s"),
        ],
    },
    "fig11": {
        "doc": "Fig. 11: full run with the steep error mode (0.1; 10; 0).",
        "scenario": "full",
        "params": {"a_e": 0.1, "C_s": 0.0},
        "figure": "Fig. 11",
        "caption": "An error that peaks at a tenth of the mesh period (a gear not yet run "
                   "in, or a worn bearing): error function, force and Δa in "
                   "periods 4 and 1, the error-free gear in grey.",
        "panels": [
            _panel("Er", "(a) error function", 4, _P4_ZOOM_S, "s"),
            _panel("Kd", "(b, c) K_d, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Da", "(d) Δa, period 4", 4, _P4_ZOOM_S, "s"),
            _panel("Kd", "(e) K_d, period 1", 1, [0.200, 0.215], "s"),
            _panel("Da", "(f) Δa, period 1", 1, [0.200, 0.215], "s"),
        ],
        "reference": {"label": "no tooth error", "params": {"e1_um": 0.0}},
    },
    "fig12": {
        "doc": "Fig. 12: random tooth-to-tooth error change r = 0.1, 0.3 and 1 (mode (0.5; 10; r)).",
        "scenario": "steady",
        "params": {"r": 0.3, "C_s": 0.0, "A": FIXED_A["fig12"]},
        "figure": "Fig. 12",
        "caption": "Deterioration spread over all teeth: every tooth's error drawn at random, "
                   "more so as r grows; error function, Δa and A_d for each r.",
        "panels": _fault_panels(("Er", "Da", "Kd1", "Ad"),
                                ("(r = 0.3) error function", "(r = 0.3) Δa", "(r = 0.3) K_d1",
                                 "(r = 0.3) A_d")),
        "variants": [
            {"label": "r = 0.1", "params": {"r": 0.1},
             "panels": _fault_panels(("Er", "Da", "Ad"),
                                     ("(r = 0.1) error function", "(r = 0.1) Δa", "(r = 0.1) A_d"))},
            {"label": "r = 0.3", "params": {"r": 0.3},
             "panels": _fault_panels(("Er", "Da", "Kd1", "Ad"),
                                     ("(r = 0.3) error function", "(r = 0.3) Δa",
                                      "(r = 0.3) K_d1", "(r = 0.3) A_d"))},
            {"label": "r = 1", "params": {"r": 1.0},
             "panels": _fault_panels(("Er", "Da", "Ad", "Dv"),
                                     ("(r = 1) error function", "(r = 1) Δa", "(r = 1) A_d",
                                      "(r = 1) Δv"))},
        ],
    },
    "fig13": {
        "doc": "Fig. 13: one cracked pinion tooth (tooth 5) at 0.68 of the mesh stiffness.",
        "scenario": "steady",
        "params": {"faults": [{"kind": "stiffness", "tooth": FAULTY_TOOTH, "factor": 0.68}], "C_s": 0.0, "A": FIXED_A["fig13"]},
        "figure": "Fig. 13",
        "caption": "A slightly cracked tooth (stiffness 0.68 C): K_d, Δa and K_d1 over one "
                   "pinion revolution, the healthy gear in grey.",
        "panels": _fault_panels(("Kd", "Da", "Kd1"), ("K_d", "Δa", "K_d1")),
        "reference": HEALTHY,
    },
    "fig14": {
        "doc": "Fig. 14: one cracked pinion tooth (tooth 5) at 0.25 of the mesh stiffness.",
        "scenario": "steady",
        "params": {"faults": [{"kind": "stiffness", "tooth": FAULTY_TOOTH, "factor": 0.25}], "C_s": 0.0, "A": FIXED_A["fig14"]},
        "figure": "Fig. 14",
        "caption": "A deeply cracked tooth (stiffness 0.25 C): K_d, Δa and K_d1, the healthy "
                   "gear in grey.",
        "panels": _fault_panels(("Kd", "Da", "Kd1"), ("K_d", "Δa", "K_d1")),
        "reference": HEALTHY,
    },
    "fig15": {
        "doc": "Fig. 15: one heavily cracked pinion tooth (tooth 5) at 0.075 of the mesh stiffness.",
        "scenario": "steady",
        "params": {"faults": [{"kind": "stiffness", "tooth": FAULTY_TOOTH, "factor": 0.075}], "C_s": 0.0, "A": FIXED_A["fig15"]},
        "figure": "Fig. 15",
        "caption": "A nearly broken-through crack (stiffness 0.075 C): K_d, Δa and A_d, the "
                   "healthy gear in grey.",
        "panels": _fault_panels(("Kd", "Da", "Ad"), ("K_d", "Δa", "A_d")) + [
            _panel("Da", "Δa, ten periods after the strike", 4, [67.0, 77.0], "T"),
            _panel("Ad", "A_d, ten periods after the strike", 4, [67.0, 77.0], "T"),
        ],
        "reference": HEALTHY,
    },
    "fig16": {
        "doc": "Fig. 16: a broken pinion tooth (tooth 5, no stiffness in single contact).",
        "scenario": "steady",
        "params": {"faults": [{"kind": "broken", "tooth": FAULTY_TOOTH}], "C_s": 0.0, "A": FIXED_A["fig16"]},
        "figure": "Fig. 16",
        "caption": "A tooth broken off: force, acceleration and the two normalised "
                   "factors over one pinion revolution, the healthy gear in grey.",
        "panels": _fault_panels(("Kd", "Da", "Kd1", "Ad"), ("K_d", "Δa", "K_d1", "A_d")),
        "reference": HEALTHY,
    },
    "fig17": {
        "doc": "Fig. 17: one pitted pinion tooth (tooth 5, 20 µm deep over the single-contact zone).",
        "scenario": "steady",
        "params": {"faults": [{"kind": "pitting", "tooth": FAULTY_TOOTH, "depth_um": 20.0,
                               "start": 0.35, "end": 0.65}], "C_s": 0.0, "A": FIXED_A["fig17"]},
        "figure": "Fig. 17",
        "caption": "A pitted tooth: the pit in the error function, then the acceleration, "
                   "the force and the two normalised factors, the healthy gear in grey.",
        "panels": _fault_panels(("Er", "Da", "Kd", "Kd1", "Ad"),
                                ("(a) error function", "Δa", "K_d", "K_d1", "A_d")),
        "reference": HEALTHY,
    },
}


def figure_names():
    """Names of the figure presets, in the paper's order."""
    return list(FIGURE_PRESETS)
