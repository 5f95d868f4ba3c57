"""`panel serve app`: the gearcore dashboard page (app/page.py assembles it).

`app` is a package of the installed distribution (pyproject.toml), so these imports
work from any working folder; bokeh runs this file as a script, not as `app.main`.
"""

import panel as pn

from app.page import build_page
from app.views import serve_styles_locally

# "filedropper": FilePond, the chunked upload of the parameter and sweep files (app/uploads.py)
pn.extension("filedropper", notifications=False, design="bootstrap")


# every stylesheet from this server (app.views.serve_styles_locally)
serve_styles_locally()
build_page(pn.state.curdoc)
