"""`panel serve app`: the gearcore dashboard page (app/page.py assembles it)."""

import sys
from pathlib import Path

def _find_root():
    """The repository folder (holding app/worker.py), whatever the server's working folder."""
    here = Path(__file__)
    for cand in (here.resolve().parent.parent, Path.cwd(), Path.cwd().parent,
                 Path(sys.argv[0]).resolve().parent):
        if (cand / "app" / "worker.py").exists():
            return str(cand)
    return str(here.resolve().parent.parent)


_ROOT = _find_root()
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)

import panel as pn  # noqa: E402

from app.page import build_page  # noqa: E402
from app.views import serve_styles_locally  # noqa: E402

# "filedropper": FilePond, the chunked upload of the parameter and sweep files (app/uploads.py)
pn.extension("filedropper", notifications=False, design="bootstrap")


# every stylesheet from this server (app.views.serve_styles_locally)
serve_styles_locally()
build_page(pn.state.curdoc)
