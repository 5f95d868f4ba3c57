"""Print the parameter table of docs/model.md from the one declaration in gearcore.

    python docs/gen_params_table.py           # print the Markdown table
    python docs/gen_params_table.py --write   # rewrite the block in docs/model.md
    python docs/gen_params_table.py --check   # exit 1 if docs/model.md is out of date

The table lies between the markers ``<!-- params:start -->`` and
``<!-- params:end -->``; everything else in model.md is left alone.
"""

import argparse
import math
import sys
from pathlib import Path

import param

from gearcore import GearboxParams
from gearcore.model.params import FAULT_KINDS, MAX_FAULTS

START = "<!-- params:start -->"
END = "<!-- params:end -->"
MODEL_MD = Path(__file__).with_name("model.md")


def fmt_number(v):
    """A number as a reader would write it: 20, 0.05, 2e9, 4294967295."""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if v == 0:
        return "0"
    if v == int(v) and abs(v) < 1e5:
        return f"{int(v)}"
    if 1e-3 <= abs(v) < 1e5:
        return repr(v)
    mant, exp = f"{v:.6e}".split("e")
    mant = mant.rstrip("0").rstrip(".")
    return f"{mant}e{int(exp)}"


def fmt_default(v):
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[]" if not v else repr(v)
    return fmt_number(v)


def fmt_range(par):
    """Interval notation: [lo, hi] inclusive, (lo, hi) exclusive."""
    if isinstance(par, param.List):
        kinds = ", ".join(FAULT_KINDS)
        return f"list of at most {MAX_FAULTS} faults ({kinds})"
    bounds = getattr(par, "bounds", None)
    if bounds is None or not isinstance(par, param.Number):
        return '"auto" or a number >= 0'
    lo, hi = bounds
    inc_lo, inc_hi = par.inclusive_bounds
    left = "-inf" if lo is None else fmt_number(lo)
    right = "inf" if hi is None else fmt_number(hi)
    kind = "integer " if isinstance(par, param.Integer) else ""
    return f"{kind}{'[' if inc_lo else '('}{left}, {right}{']' if inc_hi else ')'}"


def fmt_unit(par):
    unit = (par.metadata or {}).get("unit", "")
    return unit if unit else "-"


def table():
    """The Markdown table of every GearboxParams parameter, in declaration order."""
    rows = ["| name | default | allowed | unit | meaning |",
            "|---|---|---|---|---|"]
    for name in GearboxParams.names():
        par = GearboxParams.param[name]
        doc = " ".join((par.doc or "").split()).replace("|", "\\|")
        rows.append(f"| `{name}` | {fmt_default(par.default)} | {fmt_range(par)} | "
                    f"{fmt_unit(par)} | {doc} |")
    return "\n".join(rows) + "\n"


def replace_block(text, block):
    """`text` with the part between the markers replaced by `block`."""
    try:
        head, rest = text.split(START, 1)
        _, tail = rest.split(END, 1)
    except ValueError:
        raise SystemExit(f"{MODEL_MD}: markers {START} / {END} not found") from None
    return f"{head}{START}\n{block}{END}{tail}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--write", action="store_true", help="rewrite the block in docs/model.md")
    g.add_argument("--check", action="store_true", help="exit 1 if docs/model.md is stale")
    args = ap.parse_args(argv)
    block = table()
    if not (args.write or args.check):
        sys.stdout.write(block)
        return 0
    text = MODEL_MD.read_text()
    new = replace_block(text, block)
    if args.check:
        if new != text:
            sys.stderr.write(f"{MODEL_MD} is out of date: run python docs/gen_params_table.py --write\n")
            return 1
        return 0
    if new != text:
        MODEL_MD.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
