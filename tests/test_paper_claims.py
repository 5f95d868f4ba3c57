"""The claims of Bartelmus's paper, measured on our model (docs/paper.md, "How we measure").

Each test names the claim (a-h of the reproduction issue), computes its stated
metric with the public API and the measures of `gearcore.studies.paper`, and asserts
the threshold docs/paper.md gives.  Where our model does not do what the paper
reports, the test is a characterisation test (``test_characterisation_*``): it
asserts what the model does and says so in its docstring.  Figs. 10-17 run under
the paper's conditions (C_s = 0; the fault figures with one fixed A).

Runs are cached in module-scope fixtures; the whole file takes well under a minute
(the likeness curve is 21 steady runs).
"""

import math

import numpy as np
import pytest

import gearcore
from gearcore.diagnostics.correlation import pearson
from gearcore.model.figures import FAULTY_TOOTH, FIGURE_PRESETS, HEALTHY
from gearcore.studies import paper
from gearcore.studies.paper import (IMPULSE_RUN, fault_extent, fault_fidelity, impulse_onsets,
                                    mesh_and_natural_peaks, peak_sweep, tooth_map, tooth_spread)

ISSUE_FIGURES = ["fig2", "fig3", "fig4", "fig5", "fig9", "fig10", "fig11", "fig12", "fig13",
                 "fig14", "fig15", "fig16", "fig17"]
SIGNALS = {"Kd", "Da", "Dv", "Kd1", "Ad", "Er"}


# ---------------------------------------------------------------------------
# cached runs
# ---------------------------------------------------------------------------

class _Runs:
    """simulate() with a cache keyed by preset, scenario and overrides."""

    def __init__(self):
        self._cache = {}

    def __call__(self, name=None, scenario=None, **overrides):
        key = (name, scenario, tuple(sorted((k, repr(v)) for k, v in overrides.items())))
        if key not in self._cache:
            p = gearcore.preset(name) if name else gearcore.GearboxParams()
            sc = scenario or (gearcore.PRESETS[name]["scenario"] if name else "steady")
            self._cache[key] = gearcore.simulate(p, sc, **overrides)
        return self._cache[key]


@pytest.fixture(scope="module")
def runs():
    return _Runs()


@pytest.fixture(scope="module")
def period4(runs):
    """Period 4 of the full runs of Figs. 9 (C_s = 50) and 10 (C_s = 0)."""
    return {name: runs(name).select(period=4) for name in ("fig9", "fig10")}


def _healthy_like(runs, faulty, name=None):
    """The healthy gear with the faulty run's constant A (so that A_d compares): the
    figure's own preset without its faults, or the default gear with the run's A."""
    if name is not None:
        assert FIGURE_PRESETS[name]["params"]["A"] == faulty.meta["A"]
        return runs(name, faults=[])
    return runs(None, "steady", A=faulty.meta["A"])


# ---------------------------------------------------------------------------
# the presets themselves
# ---------------------------------------------------------------------------

def test_presets_every_figure_of_the_issue():
    for name in ISSUE_FIGURES:
        assert name in gearcore.PRESETS, name
        assert gearcore.PRESETS[name] is FIGURE_PRESETS[name]
    assert list(FIGURE_PRESETS) == ISSUE_FIGURES


@pytest.mark.parametrize("name", ISSUE_FIGURES)
def test_presets_entry_complete(name):
    e = FIGURE_PRESETS[name]
    gearcore.preset(name)  # inside the parameter bounds
    assert e["scenario"] in ("steady", "full")
    assert e["figure"] == "Fig. " + name[3:]
    for key in ("doc", "caption"):
        assert isinstance(e[key], str) and e[key].strip(), key
        assert "\n" not in e["doc"]
    if "reference" in e:
        assert set(e["reference"]) == {"label", "params"}
        gearcore.preset(name, **e["reference"]["params"])
    panels = list(e["panels"]) + [p for v in e.get("variants", []) for p in v["panels"]]
    assert panels
    for p in panels:
        assert p["signal"] in SIGNALS
        assert p["period"] in (None, 1, 2, 3, 4)
        if e["scenario"] == "steady":
            assert p["period"] in (None, 4)
        assert isinstance(p["label"], str) and p["label"]
        if p["window"] is None:
            assert p["window_unit"] is None
        else:
            t0, t1 = p["window"]
            assert t0 < t1
            assert p["window_unit"] in ("T", "s")


def test_presets_fig2_under_resonance_fig3_at_resonance():
    """fig3 reaches N = 1 by speed (5880 rpm, the motor's bound) plus 30 % softer teeth."""
    assert gearcore.modes(gearcore.preset("fig2")).N < 0.2
    m = gearcore.modes(gearcore.preset("fig3"))
    assert m.N == pytest.approx(1.0, abs=0.02)
    assert m.mesh_energy_share[m.mesh_mode] > 0.9  # a clean mesh mode, not a mixed one


def test_presets_fig3_one_peak_per_mesh_period(runs):
    """At resonance K_d swings far wider than under it and peaks once per mesh period."""
    r2, r3 = runs("fig2"), runs("fig3")
    assert np.ptp(r3.Kd) > 3 * np.ptp(r2.Kd)
    X, _ = paper.synchronous_matrix(r3, "Kd")
    mean = X.mean(axis=0)
    # one maximum per period: the average period has a single local maximum above its mean
    above = mean > mean.mean() + 0.5 * (mean.max() - mean.mean())
    assert np.count_nonzero(np.diff(above.astype(int)) == 1) <= 1


def test_presets_fig4_teeth_part_and_ring_at_the_natural_period(runs):
    r = runs("fig4")
    assert np.mean(r.Kd == 0.0) > 0.01  # contact lost once per mesh period
    assert r.Kd.max() > 2.0
    f, amp = paper.line_spectrum(r, "Kd")
    fm, fn = r.meta["f_mesh"], r.meta["f_n"]
    band = f > 1.5 * fm
    order = np.argsort(amp[band])[::-1]
    f_peak = f[band][order[0]]
    # The run repeats every T, so its ringing shows on mesh harmonics: the strongest is the
    # 6th (1960 Hz), the harmonic just below f_n = 2334 Hz (7.14 f_mesh), and no other one:
    # with the flanks apart for part of each period the mesh is on average softer than C.
    k = int(np.floor(fn / fm))
    assert abs(f_peak - (k - 1) * fm) < 0.05 * fm or abs(f_peak - k * fm) < 0.05 * fm
    assert abs(f_peak - 6 * fm) < 0.05 * fm, f"strongest line {f_peak:.0f} Hz = {f_peak / fm:.2f} f_mesh"
    assert 0.8 * fn < f_peak < fn


def test_presets_fault_figures_fault_the_same_tooth():
    factors = {"fig13": 0.68, "fig14": 0.25, "fig15": 0.075}
    for name, fac in factors.items():
        (fault,) = FIGURE_PRESETS[name]["params"]["faults"]
        assert fault == {"kind": "stiffness", "tooth": FAULTY_TOOTH, "factor": fac}
    assert FIGURE_PRESETS["fig16"]["params"]["faults"] == [{"kind": "broken", "tooth": FAULTY_TOOTH}]
    (pit,) = FIGURE_PRESETS["fig17"]["params"]["faults"]
    assert pit["kind"] == "pitting" and pit["tooth"] == FAULTY_TOOTH
    for name in ("fig13", "fig14", "fig15", "fig16", "fig17"):
        assert FIGURE_PRESETS[name]["reference"] == HEALTHY


def test_presets_fig12_variants_and_fig5_sweep():
    rs = [v["params"]["r"] for v in FIGURE_PRESETS["fig12"]["variants"]]
    assert rs == [0.1, 0.3, 1.0]
    sw = FIGURE_PRESETS["fig5"]["sweep"]
    assert [m["label"] for m in sw["modes"]] == ["(0.1; e; 0)", "(0.5; e; 0)", "(0.5; -e; 0)"]
    for v in sw["values"]:
        for m in sw["modes"]:
            gearcore.preset("fig5", **m["params"], e1_um=m["sign"] * v)


# ---------------------------------------------------------------------------
# a. with C_s = 0, K_d and Δa in period 4 are near-identical in shape
# ---------------------------------------------------------------------------

def test_claim_a_undamped_coupling_kd_and_da_alike(period4):
    """|Pearson r(K_d, Δa)| over period 4 with C_s = 0 (the paper's condition): >= 0.97
    (measured 0.976; the paper's C_s = 50 gives 0.953 and would not pass)."""
    r = pearson(period4["fig10"].Kd, period4["fig10"].Da)
    assert abs(r) >= 0.97
    assert abs(pearson(period4["fig9"].Kd, period4["fig9"].Da)) < 0.97


@pytest.fixture(scope="module")
def likeness():
    """r(K_d, Δa) and r(K_d, Δv) of steady runs against C_s (gearcore.studies.paper)."""
    return paper.coupling_damping_likeness()


def test_claim_a_coupling_damping_makes_them_diverge(likeness):
    """C_s > 0 takes Δa away from K_d, most near the pinion's damping impedance at the mesh
    mode: the least |r| (measured 0.64 near C_s = 880, estimate 2 pi f_n I_1p = 733) is far
    below the undamped 0.976; a stiff coupling (C_s >= 2e4) brings the likeness back."""
    cs, r = np.array(likeness["C_s"]), np.array(likeness["r_Kd_Da"])
    assert r[cs == 0.0][0] >= 0.97
    assert r.min() < 0.7
    assert np.all(np.diff(r[cs <= likeness["least"]]) < 0)  # falls all the way to the least
    assert 0.5 * likeness["estimate"] < likeness["least"] < 2 * likeness["estimate"]
    assert np.all(r[cs >= 2e4] > 0.98)


def test_claim_a_mesh_damping_and_friction_keep_r_from_one(runs):
    """What keeps r from 1 with C_s = 0: mesh damping (force ~ Δv) and tooth friction.

    Each removed alone raises r (C_h = 0: 0.999, mu = 0: 0.986); without both
    r = 0.99998: Δa is then the force over the gear pair's reduced mass, minus
    the slow shaft moments.
    """
    base = abs(pearson(runs("fig10", "steady").Kd, runs("fig10", "steady").Da))
    no_ch = runs("fig10", "steady", C_h=0.0)
    no_mu = runs("fig10", "steady", mu=0.0)
    neither = runs("fig10", "steady", C_h=0.0, mu=0.0)
    assert abs(pearson(no_ch.Kd, no_ch.Da)) > base + 0.01
    assert abs(pearson(no_mu.Kd, no_mu.Da)) > base + 0.005
    assert abs(pearson(neither.Kd, neither.Da)) > 0.9995


# ---------------------------------------------------------------------------
# b. Δv shows no direct similarity to K_d
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["fig9", "fig10"])
def test_claim_b_dv_far_less_like_kd_than_da(period4, name):
    """|r(K_d, Δv)| below 0.3 and below a third of |r(K_d, Δa)| (0.25 vs 0.95; 0.16 vs 0.98)."""
    s = period4[name]
    r_da, r_dv = abs(pearson(s.Kd, s.Da)), abs(pearson(s.Kd, s.Dv))
    assert r_dv < 0.3
    assert r_dv < r_da / 3


def test_claim_b_holds_only_for_weak_or_stiff_coupling_damping(likeness):
    """The claim's limit, across C_s from 0 to 1e5: Δv is far less like K_d than Δa
    (r_dv < r_da / 3) for C_s <= 50 and for C_s >= 1e4; near the least likeness Δv is as
    like K_d as Δa or more (measured for 600 <= C_s <= 1000: r_dv 0.70-0.71 against r_da
    0.64-0.66; the two cross near 550 and 1250), and from 200 to 2000 r_dv is at least
    half r_da."""
    cs = np.array(likeness["C_s"])
    r_da, r_dv = np.array(likeness["r_Kd_Da"]), np.array(likeness["r_Kd_Dv"])
    weak, stiff = cs <= 50.0, cs >= 1e4
    assert np.all(r_dv[weak | stiff] < r_da[weak | stiff] / 3)
    mid = (cs >= 600.0) & (cs <= 1000.0)
    assert np.all(r_dv[mid] >= r_da[mid])
    wide = (cs >= 200.0) & (cs <= 2000.0)
    assert np.all(r_dv[wide] > r_da[wide] / 2)


# ---------------------------------------------------------------------------
# c. the error function's rise and fall each start an impulse
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module", params=[0.5, 0.1], ids=["a=0.5", "a=0.1"])
def onsets(request, runs):
    a = request.param
    with_e = runs(None, "steady", a_e=a, **IMPULSE_RUN)
    without = runs(None, "steady", a_e=a, e1_um=0.0, **IMPULSE_RUN)
    return a, impulse_onsets(with_e, without)


def test_claim_c_impulses_start_at_zero_and_a(onsets):
    """In every mesh period the two impulses of the error part of Δa start within 0.02 of
    tau = 0 and tau = a (measured: within 0.0025)."""
    a, on = onsets
    assert len(on) >= 15
    assert np.max(np.abs(on[:, 0] - 0.0)) <= 0.02
    assert np.max(np.abs(on[:, 1] - a)) <= 0.02


def test_claim_c_impulses_divide_the_period(onsets):
    """a = 0.5 divides the mesh period into equal parts, a = 0.1 into 0.1 and 0.9."""
    a, on = onsets
    first = np.median(on[:, 1] - on[:, 0])
    second = 1.0 - first
    if a == 0.5:
        assert abs(first - second) <= 0.04
    else:
        assert first == pytest.approx(0.1, abs=0.02)
        assert second == pytest.approx(0.9, abs=0.02)
        assert second / first > 5


@pytest.mark.parametrize("a", [0.5, 0.1])
def test_characterisation_claim_c_impulses_no_clearer_in_da_than_in_kd(runs, a):
    """DIFFERS from the paper, which sees the two impulses better in Δa than in the force.

    Clarity = the impulse's height within 0.08 of a period after each corner of the error
    function over the rms of the error's part elsewhere in the period (C_s = 0, the paper's
    condition): in our model Δa and K_d show them equally (measured a = 0.5: 2.13 against
    1.99; a = 0.1: 3.53 against 3.94), since Δa is nearly the force over the pair's reduced
    mass (claim a).  Both stand out of their period (clarity > 1.5)."""
    kw = dict(IMPULSE_RUN, a_e=a)
    with_e, without = runs("fig10", "steady", **kw), runs("fig10", "steady", e1_um=0.0, **kw)
    c_da = paper.impulse_clarity(with_e, without, "Da", a)
    c_kd = paper.impulse_clarity(with_e, without, "Kd", a)
    assert c_da > 1.5 and c_kd > 1.5
    assert c_da == pytest.approx(c_kd, rel=0.25)


# ---------------------------------------------------------------------------
# d. one cracked tooth: 0.68 C, 0.25 C, 0.075 C
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def crack(runs):
    out = {}
    for name in ("fig13", "fig14", "fig15", "fig16", "fig17"):
        r = runs(name)
        out[name] = (r, _healthy_like(runs, r, name))
    return out


@pytest.mark.parametrize("signal", ["Kd", "Da", "Kd1"])
def test_claim_d_068_small_change_at_the_faulty_tooth(crack, signal):
    """0.68 C: the largest departure from the healthy gear is below half the healthy swing
    (measured 0.39 K_d, 0.44 Δa, 0.39 K_d1) and sits at the faulty tooth."""
    r, ref = crack["fig13"]
    dev, teeth = tooth_map(r, ref, signal)
    assert 0.05 < dev.max() < 0.5
    assert teeth[np.argmax(dev)] in (FAULTY_TOOTH - 1, FAULTY_TOOTH, FAULTY_TOOTH + 1)


@pytest.mark.parametrize("signal", ["Kd", "Da", "Kd1"])
def test_claim_d_025_change_easy_to_identify(crack, signal):
    """0.25 C: the faulty tooth departs by more than twice the healthy swing (measured 3.0,
    3.4, 2.9) and nothing else in the revolution departs by 10 % of it."""
    r, ref = crack["fig14"]
    dev, teeth = tooth_map(r, ref, signal)
    assert dev.max() > 2.0
    assert teeth[np.argmax(dev)] == FAULTY_TOOTH
    assert fault_extent(r, ref, signal) <= 4


def test_claim_d_0075_one_disturbance_in_da(crack):
    """0.075 C: Δa is disturbed in at most 4 mesh periods per pass of the tooth (its own,
    its two load-sharing neighbours and one of ringing; measured 4)."""
    r, ref = crack["fig15"]
    dev, teeth = tooth_map(r, ref, "Da")
    assert teeth[np.argmax(dev)] in (FAULTY_TOOTH, FAULTY_TOOTH + 1)
    assert fault_extent(r, ref, "Da") <= 4


def test_characterisation_claim_d_0075_kd_disturbed_long_with_undamped_coupling(crack, runs):
    """FAILS the paper's claim under its own conditions: with C_s = 0, K_d of the 0.075 C
    crack is off the healthy curve (by 10 % of its swing) for most of the revolution
    (measured 18 of 20 mesh periods), not once: the strike sets the motor and shaft
    swinging and nothing damps that swing.  With the coupling damped (C_s = 50) K_d shows
    one disturbance (at most 4 periods)."""
    r, ref = crack["fig15"]
    dev, teeth = tooth_map(r, ref, "Kd")
    assert teeth[np.argmax(dev)] in (FAULTY_TOOTH, FAULTY_TOOTH + 1)
    assert fault_extent(r, ref, "Kd") >= 10
    damped = runs("fig15", C_s=50.0, A="auto")
    assert fault_extent(damped, _healthy_like(runs, damped), "Kd") <= 4


def test_claim_d_0075_ad_disturbed_over_several_teeth(crack):
    """0.075 C: A_d departs by more than 10 % of its healthy swing over at least 6 mesh
    periods, and at least twice as many as Δa (measured 9 against 4).

    Why: the strike sets the input shaft swinging for many teeth; A_d divides
    (A + Δa r1) by the input moment, and its constant A (large here, 540 N m)
    turns that slow swing into visible disturbances.
    """
    r, ref = crack["fig15"]
    n_ad = fault_extent(r, ref, "Ad")
    n_da = fault_extent(r, ref, "Da")
    assert n_ad >= 6
    assert n_ad >= 2 * n_da


def test_claim_d_deviation_grows_as_stiffness_falls(crack):
    peaks = [tooth_map(*crack[n], "Kd")[0].max() for n in ("fig13", "fig14", "fig15")]
    assert peaks[0] < peaks[1] < peaks[2]


# ---------------------------------------------------------------------------
# e. broken tooth and pitting: K_d1 or A_d do not map one-to-one
# ---------------------------------------------------------------------------

def test_claim_e_healthy_kd1_and_ad_image_the_force(runs):
    """Baseline: on a healthy gear K_d1 follows K_d and A_d follows Δa (r >= 0.99)."""
    h = runs(None, "steady")
    assert fault_fidelity(h, "Kd1", "Kd") >= 0.99
    assert fault_fidelity(h, "Ad", "Da") >= 0.99


def test_claim_e_broken_tooth_kd1_and_ad_not_one_to_one(crack):
    """Broken tooth: around it K_d1 no longer follows K_d, nor A_d Δa (r < 0.5; measured 0.05
    and -0.01): the strike unloads the input shaft and both divide by a moment near zero."""
    r, _ = crack["fig16"]
    assert fault_fidelity(r, "Kd1", "Kd") < 0.5
    assert fault_fidelity(r, "Ad", "Da") < 0.5


def test_claim_e_broken_tooth_ad_disturbed_all_revolution(crack):
    """Broken tooth: A_d is off its healthy curve over the whole revolution (20 of 20)."""
    r, ref = crack["fig16"]
    assert fault_extent(r, ref, "Ad") >= 15


def test_claim_e_broken_tooth_force_disturbance_at_the_tooth(crack):
    """K_d's largest departure is at the broken tooth and 20 times anything a few teeth on.

    (By our 10 % threshold K_d too stays disturbed for many teeth after this strike, the
    shaft's torsional swing; docs/paper.md reports it.)"""
    r, ref = crack["fig16"]
    dev, teeth = tooth_map(r, ref, "Kd")
    j = int(np.argmax(dev))
    assert teeth[j] == FAULTY_TOOTH
    assert dev[j] > 20 * dev[j + 3:j + 15].max()


def test_characterisation_claim_e_pitting_maps_one_to_one_in_our_model(crack):
    """DISAGREES with the paper: a 20 um pit maps one-to-one in every signal of our model.

    K_d1 and A_d are disturbed in the same 2 mesh periods as K_d and Δa and keep
    following them (r >= 0.99): the pit's force dip is too short and too small to
    move the input moment, the only thing that separates K_d1 from K_d.
    """
    r, ref = crack["fig17"]
    n = {s: fault_extent(r, ref, s) for s in ("Kd", "Da", "Kd1", "Ad")}
    assert n["Kd1"] == n["Kd"] <= 3
    assert n["Ad"] == n["Da"] <= 3
    assert fault_fidelity(r, "Kd1", "Kd") >= 0.99
    assert fault_fidelity(r, "Ad", "Da") >= 0.99


def test_claim_e_deep_pit_spreads_ad(runs):
    """A pit deep enough to part the teeth (100 um over tau 0.1-0.9) does spread A_d:
    at least twice as many disturbed periods as Δa (measured 7 against 3); K_d1 still not."""
    pit = [{"kind": "pitting", "tooth": FAULTY_TOOTH, "depth_um": 100.0, "start": 0.1, "end": 0.9}]
    r = runs(None, "steady", faults=pit)
    ref = _healthy_like(runs, r)
    assert fault_extent(r, ref, "Ad") >= 2 * fault_extent(r, ref, "Da")
    assert fault_extent(r, ref, "Kd1") <= fault_extent(r, ref, "Kd") + 1


# ---------------------------------------------------------------------------
# f. A_d follows the distributed condition change r
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def spreads(runs):
    return {rv: {s: tooth_spread(runs("fig12", r=rv), s) for s in ("Ad", "Da")}
            for rv in (0.0, 0.1, 0.3, 1.0)}


def test_claim_f_ad_spread_grows_with_r(spreads):
    """Tooth-to-tooth spread of A_d (seed 0): 0.010, 0.013, 0.026, 0.079 for r = 0, 0.1, 0.3, 1."""
    s = [spreads[rv]["Ad"] for rv in (0.0, 0.1, 0.3, 1.0)]
    assert s[0] < s[1] < s[2] < s[3]
    assert s[3] > 4 * s[1]


def test_characterisation_claim_f_ad_no_more_sensitive_than_da(spreads):
    """Our model: A_d's spread equals Δa's within 10 % (the paper calls A_d very good; here it
    is as good as Δa, since A_d is Δa over a nearly steady input moment)."""
    for rv in (0.1, 0.3, 1.0):
        assert spreads[rv]["Ad"] == pytest.approx(spreads[rv]["Da"], rel=0.1)


@pytest.mark.parametrize("seed", [1, 2])
def test_claim_f_other_seeds(runs, seed):
    s = [tooth_spread(runs("fig12", r=rv, seed=seed), "Ad") for rv in (0.1, 0.3, 1.0)]
    assert s[0] < s[1] < s[2]


# ---------------------------------------------------------------------------
# g. the run-up period shows both T and T_n
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["fig9", "fig10"])
@pytest.mark.parametrize("signal", ["Kd", "Da"])
def test_claim_g_period1_spectrum_shows_mesh_and_natural_frequency(runs, name, signal):
    """Period-1 spectrum: a line at the mesh frequency standing >= 5 times above its
    surroundings (measured 10-59); above 1.5 f_mesh the energy is centred on f_n (rms
    frequency within 10 %: 2257-2310 Hz against 2334 Hz) and the strongest component lies
    within half a mesh frequency of f_n, stronger than the mesh line (2331 Hz, 2.0-5.2
    times the mesh line)."""
    g = mesh_and_natural_peaks(runs(name), signal, period=1)
    assert g["mesh_prominence"] >= 5
    assert g["f_rms"] == pytest.approx(g["f_n"], rel=0.1)
    assert abs(g["f_peak"] - g["f_n"]) <= 0.5 * g["f_mesh"]
    assert g["peak_over_mesh"] > 1.0


@pytest.mark.parametrize("C", [1e9, 3e9])
def test_claim_g_natural_content_follows_f_n(runs, C):
    """Control: softer or stiffer teeth move f_n (1664 Hz, 2850 Hz) and the period-1 energy
    above the mesh moves with it (rms frequency within 10 %), while the mesh line stays."""
    g = mesh_and_natural_peaks(runs("fig9", C=C), "Da", period=1)
    assert g["f_n"] != pytest.approx(2333.5, rel=0.1)
    assert g["f_rms"] == pytest.approx(g["f_n"], rel=0.1)
    assert g["mesh_prominence"] >= 5


# ---------------------------------------------------------------------------
# h. Fig. 5: peak K_d against e
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sweep():
    return peak_sweep("fig5")


@pytest.mark.parametrize("mode", ["(0.1; e; 0)", "(0.5; e; 0)", "(0.5; -e; 0)"])
def test_claim_h_peak_kd_grows_with_e(sweep, mode):
    """From 10 um on, peak K_d rises with every step of |e|; by 50 um it has gained more than
    5 % of the nominal force over the error-free gear (measured 0.67, 0.10, 0.14)."""
    e, kd = sweep[mode]
    sel = e >= 10.0
    assert np.all(np.diff(kd[sel]) > 0)
    assert kd[e == 50.0][0] - kd[e == 0.0][0] > 0.05


@pytest.mark.parametrize("mode", ["(0.1; e; 0)", "(0.5; e; 0)"])
def test_characterisation_claim_h_small_errors_hidden_by_stiffness_variation(sweep, mode):
    """Our model: up to 10 um the peak stays within 0.01 of the error-free 1.160, because the
    change from two pairs to one in contact already makes a ~9 um transmission error."""
    e, kd = sweep[mode]
    assert np.all(np.abs(kd[e <= 10.0] - kd[e == 0.0][0]) < 0.01)


def test_claim_h_peak_depends_on_error_mode(sweep):
    """At 50 um the modes give 1.83, 1.26 and 1.30: the steep error raises the peak most,
    and a hollow (-e) profile differs from a full (+e) one."""
    at = {m: sweep[m][1][-1] for m in sweep}
    assert at["(0.1; e; 0)"] > at["(0.5; -e; 0)"] + 0.3
    assert abs(at["(0.5; -e; 0)"] - at["(0.5; e; 0)"]) > 0.02
    # the steep mode lies above the others everywhere past 15 um
    e = sweep["(0.1; e; 0)"][0]
    sel = e >= 15.0
    assert np.all(sweep["(0.1; e; 0)"][1][sel] > sweep["(0.5; e; 0)"][1][sel])
    assert np.all(sweep["(0.1; e; 0)"][1][sel] > sweep["(0.5; -e; 0)"][1][sel])


def test_measure_all_numbers_are_finite():
    """docs/paper.md quotes `gearcore.studies.paper.measure_all`; every number in it is finite."""
    m = paper.measure_all()

    def flat(v):
        if isinstance(v, dict):
            for x in v.values():
                yield from flat(x)
        elif isinstance(v, (list, tuple)):
            for x in v:
                yield from flat(x)
        else:
            yield v

    assert all(math.isfinite(x) for x in flat(m))


def test_figures_default_mesh_period_is_the_default_drives():
    """gearcore.model.figures holds the default drive's mesh period as a number (it imports
    nothing); it must be the T the model computes for the defaults (2*pi/(w_op*z1))."""
    from gearcore.model.figures import DEFAULT_MESH_PERIOD_S
    from gearcore.model.simulate import derived
    assert DEFAULT_MESH_PERIOD_S == pytest.approx(derived(gearcore.GearboxParams())["T"], rel=1e-12)
    assert DEFAULT_MESH_PERIOD_S == pytest.approx(60.0 / (980.0 * 20), rel=1e-12)

