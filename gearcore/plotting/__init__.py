"""Plots of a run: what they show (numpy) apart from how Bokeh draws it.

- `gearcore.plotting.frames`: a run and a window -> the numbers every panel shows
  (plain numpy; imports no Bokeh, so workers and the command line can use it);
- `gearcore.plotting.panels`: the Bokeh figures that draw a frame, built once;
- `gearcore.plotting.export`: the five panels with a caption as one PNG file.

This package's ``__init__`` imports none of them.
"""
