"""The import graph of gearcore/ and app/: no cycles, and every module imports on its own.

The graph is read from the source with `ast`, so imports inside functions count as much
as those at the top of a file: a loop hidden in a function still makes one module need
the other half-built.  An edge A -> B means that some statement of A imports B (or a name
of B); ``import a.b.c`` and ``from a.b import c`` also load ``a`` and ``a.b``, so those
count too, except the packages that contain A itself (Python has loaded them already).
"""

import ast
import json
import subprocess
import sys
import textwrap
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("gearcore", "app")


def _modules():
    """Dotted name -> (file, is_package) for every module of PACKAGES."""
    mods = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            if is_pkg:
                parts = parts[:-1]
            mods[".".join(parts)] = (f, is_pkg)
    return mods


def _ancestors(name):
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def _imported(node, name, is_pkg):
    """Dotted names an import statement of module `name` loads (relative ones resolved)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    package = name if is_pkg else name.rpartition(".")[0]
    if node.level:
        base = package.split(".")
        base = base[:len(base) - node.level + 1]
        if node.module:
            base.append(node.module)
        module = ".".join(base)
    else:
        module = node.module
    # `from m import x`: x is a submodule m.x, or a name of m (which loads m)
    return [module] + [f"{module}.{a.name}" for a in node.names]


@lru_cache(maxsize=1)
def import_graph():
    """Module -> set of modules of PACKAGES it imports (directly)."""
    mods = _modules()
    graph = {}
    for name, (path, is_pkg) in mods.items():
        own = set(_ancestors(name))
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for target in _imported(node, name, is_pkg):
                if isinstance(node, ast.ImportFrom) and target not in mods:
                    continue  # a name, not a submodule: its module is listed too
                for t in _ancestors(target) + [target]:
                    if t in mods and t != name and t not in own:
                        edges.add(t)
        graph[name] = edges
    return graph


def cycles(graph):
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _describe(graph, comp):
    inside = set(comp)
    return "; ".join(f"{v} -> {', '.join(sorted(graph[v] & inside))}" for v in comp)


def test_cycles_finds_a_loop_and_passes_a_tree():
    """The walk itself: a loop of three is found, a diamond is not a loop."""
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b", "c"}, "b": {"d"}, "c": {"d"}, "d": set()}) == []


def test_import_graph_reads_relative_and_function_imports():
    """The graph holds imports made inside functions and resolves relative ones."""
    g = import_graph()
    assert "gearcore.model.kernel" in g["gearcore.model.simulate"]  # `from . import kernel as K`
    assert "gearcore.model.params" in g["gearcore"]
    assert all(not v.startswith("gearcore.") or v in g for e in g.values() for v in e)


def test_gearcore_has_no_import_cycle():
    g = import_graph()
    found = [c for c in cycles(g) if all(m.split(".")[0] == "gearcore" for m in c)]
    assert not found, "import cycles in gearcore/: " + " | ".join(_describe(g, c) for c in found)


def test_app_has_no_import_cycle():
    g = import_graph()
    found = [c for c in cycles(g) if any(m.split(".")[0] == "app" for m in c)]
    assert not found, "import cycles through app/: " + " | ".join(_describe(g, c) for c in found)


def test_gearcore_never_imports_app():
    g = import_graph()
    back = sorted(f"{a} -> {b}" for a, e in g.items() if a.split(".")[0] == "gearcore"
                  for b in e if b.split(".")[0] == "app")
    assert not back, f"gearcore imports app: {back}"


# Each module in a fresh interpreter: one child process imports them one by one, each
# after removing every module of PACKAGES that the previous import loaded (and what those
# loaded from third parties stays, which is what makes this fast: numba, panel and Bokeh
# load once).  A module that only imports when another of ours was loaded first fails.
_CHILD = textwrap.dedent("""
    import importlib, json, os, sys, traceback
    names = json.loads(sys.argv[1])
    own = tuple(sys.argv[2].split(","))
    failed = {}
    for name in names:
        for m in [m for m in sys.modules if m.split(".")[0] in own]:
            del sys.modules[m]
        try:
            importlib.import_module(name)
        except BaseException:
            failed[name] = traceback.format_exc(limit=3)
            continue
        # an installed copy elsewhere (an editable install's finder) must not stand in
        # for a module missing here
        away = sorted(m for m, mod in list(sys.modules.items()) if m.split(".")[0] in own
                      and not os.path.abspath(getattr(mod, "__file__", None) or os.getcwd())
                      .startswith(os.getcwd() + os.sep))
        if away:
            failed[name] = "loaded from outside this checkout: " + ", ".join(away)
    print(json.dumps(failed))
""")

#: Modules not imported here: the served page script runs only under ``panel serve``
#: (it builds the page of the session it is run for, and there is none outside a server).
SERVED_SCRIPTS = {"app.main"}


def _importable_modules():
    return [m for m in _modules() if m not in SERVED_SCRIPTS and not m.endswith("__main__")]


def _import_each(names, packages=PACKAGES, cwd=ROOT):
    proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(names), ",".join(packages)],
                          cwd=cwd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("package", PACKAGES)
def test_each_module_imports_on_its_own(package):
    """Every module imports with none of ours loaded before it (each in a clean slate)."""
    pytest.importorskip("panel")  # app/ needs the app extra; gearcore's plotting needs Bokeh
    names = [m for m in _importable_modules() if m.split(".")[0] == package]
    failed = _import_each(names)
    assert not failed, "\n".join(f"{k}:\n{v}" for k, v in failed.items())


def test_import_each_catches_a_module_that_needs_another_first(tmp_path):
    """The child's clean slate: a module that works only after another was loaded fails."""
    pkg = tmp_path / "probe_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "first.py").write_text("X = 1\n")
    (pkg / "second.py").write_text("import sys\nY = sys.modules['probe_pkg.first'].X\n")
    failed = _import_each(["probe_pkg.first", "probe_pkg.second"], ("probe_pkg",), tmp_path)
    assert list(failed) == ["probe_pkg.second"]


#: The rooms of gearcore/, bottom to top: a module imports only from its own room and
#: the rooms below it (docs/architecture.md).
ROOMS = ("model", "diagnostics", "plotting", "studies", "cli")


def _room(name):
    parts = name.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in ROOMS else None


def test_gearcore_rooms_import_only_downwards():
    """model <- diagnostics <- plotting <- studies <- cli: no arrow runs back up."""
    g = import_graph()
    up = sorted(f"{a} -> {b}" for a, e in g.items() if _room(a) for b in e
                if _room(b) and ROOMS.index(_room(b)) > ROOMS.index(_room(a)))
    assert not up, f"imports from a room above: {up}"
    rooms = {_room(m) for m in g if m.startswith("gearcore.")} - {None}
    assert rooms == set(ROOMS), rooms  # every room holds modules
    flat = sorted(m for m in g if m.startswith("gearcore.") and _room(m) is None
                  and m != "gearcore.__main__")
    assert not flat, f"modules outside the rooms: {flat}"


def test_the_frames_and_the_package_import_no_bokeh():
    """Numpy-only frames for workers and the command line; Bokeh only for panels and PNGs."""
    code = ("import sys, gearcore, gearcore.plotting.frames, gearcore.studies.sweep, "
            "gearcore.diagnostics.analysis, app.jobs; "
            "print(sorted(m for m in ('bokeh', 'panel') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"
    code = "import sys, gearcore.plotting.panels; print('bokeh' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.stdout.strip() == "True", proc.stderr[-2000:]  # the check above can fail


#: Dotted names not to resolve: the dashboard's logger, and the command line's
#: ``python -m gearcore`` entry (importing it runs the command line).
NOT_OBJECTS = {"gearcore.app", "gearcore.__main__"}


def _resolves(name):
    """Whether a dotted name is a module of this checkout or an attribute of one.

    Only files of this checkout are imported: an installed copy elsewhere (an editable
    install's finder) would otherwise answer for a module that is missing here."""
    import importlib
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        base = ROOT.joinpath(*parts[:k])
        if not (base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()):
            continue
        obj = importlib.import_module(".".join(parts[:k]))
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_every_dotted_gearcore_name_in_docs_and_code_exists():
    """Every dotted gearcore name in the docs, the README and the code can be followed."""
    import re
    pytest.importorskip("bokeh")  # some citations name the panels
    pattern = re.compile(r"(?<![\w./-])gearcore(?:\.[A-Za-z_]\w*)+")
    files = [ROOT / "README.md", ROOT / "Dockerfile", *sorted((ROOT / "docs").glob("*.md"))]
    for folder in ("gearcore", "app", "tests", "benchmarks", "scripts"):
        files += sorted((ROOT / folder).rglob("*.py"))
    names, bad = set(), []
    for f in files:
        for m in pattern.finditer(f.read_text(encoding="utf-8")):
            names.add(m.group(0))
            if m.group(0) not in NOT_OBJECTS and not _resolves(m.group(0)):
                bad.append(f"{f.relative_to(ROOT)}: {m.group(0)}")
    assert len(names) > 100
    assert not bad, bad
    assert not _resolves(".".join(("gearcore", "params", "GearboxParams")))  # the flat paths are gone
