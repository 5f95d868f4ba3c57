"""gearcore render: the figure presets drawn as PNG (gearcore/studies/render.py)."""

import io
import subprocess
import sys

import pytest

pytest.importorskip("bokeh")

from gearcore import cli  # noqa: E402
from gearcore.model.figures import FIGURE_PRESETS  # noqa: E402
from gearcore.studies.render import _png_size, preset_layout  # noqa: E402


def _figures(layout):
    from bokeh.models import Div

    return [c for c in layout.children if not isinstance(c, Div)]


@pytest.mark.parametrize("name", ["fig2", "fig9", "fig12", "fig15", "fig17"])
def test_render_layout_one_figure_per_panel(name):
    e = FIGURE_PRESETS[name]
    panels = e["panels"] if "variants" not in e else [p for v in e["variants"] for p in v["panels"]]
    figs = _figures(preset_layout(name))
    assert len(figs) == len(panels)
    for fig, panel in zip(figs, panels):
        assert fig.title.text.startswith(panel["label"])
        assert fig.xaxis[0].axis_label  # units on the time axis
        assert "[" in fig.yaxis[0].axis_label  # units on the value axis


def test_render_layout_window_and_reference():
    """fig15: panels show the preset's window in mesh periods, the healthy gear in grey."""
    figs = _figures(preset_layout("fig15"))
    kd = figs[0]
    assert (kd.x_range.start, kd.x_range.end) == (60.0, 80.0)
    ref = kd.select_one({"name": "refs"})
    assert ref is not None and len(ref.data["Kd"]) > 0


def test_render_layout_sweep_fig5():
    (fig,) = _figures(preset_layout("fig5"))
    lines = [r for r in fig.renderers if r.glyph.__class__.__name__ == "Line"]
    assert len(lines) == 3


@pytest.mark.parametrize("argv, message", [
    (["render"], "either --preset"),
    (["render", "--preset", "default", "--out", "x.png"], "not a figure preset"),
    (["render", "--preset", "fig2", "--out", "x.jpg"], ".png"),
    (["render", "--preset", "fig2"], ".png"),
    (["render", "--all", "--out", "x.png"], "--out-dir"),
    (["render", "--preset", "fig2", "--out", "/no/such/folder/x.png"], "does not exist"),
    # the figure beyond the paper is a name render takes (the check reaches the folder)
    (["render", "--preset", "coupling_damping", "--out", "/no/such/folder/x.png"], "does not exist"),
    (["render", "--preset", "fig2", "--out", "x.png", "--width", "10"], "--width"),
])
def test_render_cli_bad_input(argv, message):
    out, err = io.StringIO(), io.StringIO()
    assert cli.main(argv, out=out, err=err) == cli.EXIT_BAD_INPUT
    assert message in err.getvalue()
    assert "Traceback" not in err.getvalue()


@pytest.mark.browser
def test_render_cli_fig15_writes_a_png(tmp_path):
    """`gearcore render --preset fig15 --out x.png` writes a real, non-blank PNG."""
    from PIL import Image

    path = tmp_path / "x.png"
    proc = subprocess.run([sys.executable, "-m", "gearcore", "render", "--preset", "fig15",
                           "--out", str(path)], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert path.stat().st_size > 50_000
    w, h = _png_size(path)
    assert w == 1100
    assert 600 <= h <= 4000  # caption and five panels of about 185 px
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        colors = im.convert("RGB").getcolors(maxcolors=1 << 20)
    assert colors is not None and len(colors) > 50  # lines and text, not a blank page
