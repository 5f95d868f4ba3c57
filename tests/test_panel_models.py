"""The five panels and the overview strip built with fewer Bokeh models (issue 17, part 2).

Each model costs every page's build; the plots share the models that have no view in
the browser (`gearcore.plotting.panels._Shared`).  What a user sees and uses must stay: a
unit on every axis, grids, the same tools on each panel, the lines bound to the
sources the page updates.  Before, with `bokeh.plotting.figure`, the plots were 325
models.
"""

from bokeh.document import Document
from bokeh.models import BoxZoomTool, Grid, HoverTool

from gearcore.plotting.frames import PANELS, X_UNITS
from gearcore.plotting.panels import PanelSet


def _models(root):
    doc = Document()
    doc.add_root(root)
    return doc.models


def test_plots_keep_units_grids_and_tools_with_a_third_fewer_models():
    ps = PanelSet()
    n = len(_models(ps.layout))
    assert n <= 240, n
    for k, (name, sym, unit, _) in enumerate(PANELS):
        fig = ps.figures[name]
        assert [a.axis_label for a in fig.left] == [f"{sym} [{unit}]"]
        last = k == len(PANELS) - 1
        assert [a.axis_label for a in fig.below] == ([X_UNITS["ms"]] if last else [])
        assert sorted(g.dimension for g in fig.center if isinstance(g, Grid)) == [0, 1]
        kinds = [(type(t).__name__, getattr(t, "dimensions", None)) for t in fig.toolbar.tools]
        assert kinds == [("PanTool", "width"), ("WheelZoomTool", "width"),
                         ("BoxZoomTool", "width"), ("BoxZoomTool", "both"),
                         ("WheelZoomTool", "height"), ("ResetTool", None), ("SaveTool", None),
                         ("HoverTool", None)]
        assert fig.toolbar.active_scroll is fig.toolbar.tools[1]
        # the zoom boxes and the hover are each the panel's own (they have views)
        assert isinstance(fig.toolbar.tools[-1], HoverTool)
        assert {r.data_source.name for r in fig.renderers} >= {"lines", "refs", "teeth", "periods"}
    ov = ps.overview
    assert ov.yaxis[0].axis_label == "K_d [-]" and ov.xaxis[0].axis_label == X_UNITS["ms"]
    # a unit change reaches the one time axis of the panels and the strip's
    ps.set_x_unit("T")
    assert ps.figures["Ad"].xaxis[0].axis_label == X_UNITS["T"]
    assert ov.xaxis[0].axis_label == X_UNITS["T"]
    # shared: the scale (the browser clones it for each plot); not shared: whatever has
    # a view in the browser (a zoom box's rectangle, each axis, each grid)
    plots = [*ps.figures.values(), ov]
    assert len({id(f.x_scale) for f in plots} | {id(f.y_scale) for f in plots}) == 1
    for kind in (lambda f: [t.overlay for t in f.toolbar.tools if isinstance(t, BoxZoomTool)],
                 lambda f: [*f.left, *f.below], lambda f: [g for g in f.center if isinstance(g, Grid)]):
        views = [m for f in plots for m in kind(f)]
        assert len({id(m) for m in views}) == len(views)
