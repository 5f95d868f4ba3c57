"""The lessons file: its schema, the checker's line numbers and `gearcore lessons --check`."""

import io
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from gearcore.studies import lessons as L
from gearcore.cli import main
from gearcore.model.figures import FIGURE_PRESETS

ROOT = Path(__file__).resolve().parents[1]
GOOD = textwrap.dedent("""\
    version: 1
    title: A course
    lessons:
      - id: one
        preset: fig10
        title: One
        text: A lesson.
        focus: Da
        task:
          question: Will it rise?
          measure: {kind: peak, signal: Kd}
          change: {params: {C_s: 50}}
          predict:
            kind: direction
            choices: {higher: Up, lower: Down}
    """)


def line_of(text, needle):
    """1-based line of the first line holding `needle` (found here, not by the checker)."""
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def test_the_packaged_lessons_are_valid_and_cover_every_figure():
    ls = L.default_lessons()
    assert ls.ids == list(FIGURE_PRESETS)
    assert L.check_file(ROOT / "gearcore" / "studies" / "data" / "lessons.yaml") == []
    for lesson in ls:
        assert lesson["focus"] in L.SIGNALS
        for key in ("text", "notes", "caption"):  # no file paths (docs/..., .md, .py)
            assert not re.search(r"\w/\w+\.\w+|\bdocs/|\.(md|py)\b", lesson[key]), lesson["id"]
        # where the paper draws a second run (the figure preset's reference), the lesson pins it
        ref = FIGURE_PRESETS[lesson["preset"]].get("reference")
        assert (lesson["pin"] is not None) == (ref is not None), lesson["id"]
        if ref:
            assert lesson["pin"]["params"] == ref["params"]
    assert {les["id"] for les in ls if les["draw"]} == {"fig11", "fig12", "fig17"}


def test_a_good_file_loads():
    ls = L.load_text(GOOD)
    assert ls.title == "A course" and ls.ids == ["one"]
    task = ls[0]["task"]
    assert task["change"] == {"params": {"C_s": 50}, "by": "button", "text": ""}
    assert [c["key"] for c in task["predict"]["choices"]] == ["higher", "lower"]


@pytest.mark.parametrize("old, new, needle, words", [
    ("preset: fig10", "preset: fig99", "preset: fig99", "preset = 'fig99'"),
    ("focus: Da", "focus: Dx", "focus: Dx", "allowed: Kd, Da, Dv, Kd1, Ad"),
    ("title: One", "tilte: One", "tilte", "did you mean 'title'"),
    ("{C_s: 50}", "{C_s: -5}", "C_s: -5", "0 <= C_s <= 100000"),
    ("{C_s: 50}", "{Cs: 5}", "Cs: 5", "did you mean 'C_s'"),
    ("signal: Kd}", "signal: Kd, period: 5}", "period: 5", "period must be 1, 2, 3 or 4"),
    ("preset: fig10", "preset: fig10\n    scenario: steady", "period: 3", "applies to the full run"),
    ("kind: peak", "kind: peek", "kind: peek", "allowed: pearson, peak"),
    ("text: A lesson.", "text: see docs/paper.md", "docs/paper.md", "file path"),
    ("    task:\n", "    links: [{label: x, url: docs/a.md}]\n    task:\n", "url: docs", "http"),
    ("id: one", "id: one two", "id: one two", "letters, digits"),
    ("version: 1", "version: 2", "version: 2", "allowed: 1"),
])
def test_each_mistake_names_its_line(old, new, needle, words):
    text = GOOD.replace(old, new, 1)
    if "scenario: steady" in new:
        text = text.replace("signal: Kd}", "signal: Kd, period: 3}")
    problems = L.check_text(text)
    assert problems, text
    lines = [p.line for p in problems if words in p.message]
    assert lines == [line_of(text, needle)], problems


def test_missing_key_named_at_the_lesson_and_syntax_errors_at_their_line():
    text = GOOD.replace("    focus: Da\n", "")
    (p,) = L.check_text(text)
    assert "no 'focus'" in p.message and p.line == line_of(text, "- id: one")
    text = GOOD.replace("title: One", "title: [One")
    (p,) = L.check_text(text)
    assert p.message.startswith("not valid YAML") and p.line >= line_of(text, "[One")
    text = GOOD + GOOD.split("lessons:\n", 1)[1]  # the same lesson twice
    dup = [p for p in L.check_text(text) if "ids must differ" in p.message]
    second = [i for i, ln in enumerate(text.splitlines(), 1) if "id: one" in ln][1]
    assert [p.line for p in dup] == [second]


def test_the_check_command_exits_2_and_names_each_line(tmp_path):
    bad = GOOD.replace("focus: Da", "focus: Dx").replace("{C_s: 50}", "{C_s: -5}")
    path = tmp_path / "course.yaml"
    path.write_text(bad)
    code, out, err = run("lessons", "--check", str(path))
    assert code == 2 and out == ""
    assert f"{path}:{line_of(bad, 'focus: Dx')}: focus = 'Dx'" in err
    assert f"{path}:{line_of(bad, 'C_s: -5')}: " in err
    assert "2 mistakes; the file was not accepted." in err
    path.write_text(GOOD)
    code, out, err = run("lessons", "--check", str(path))
    assert code == 0 and "1 lessons, 1 with a task; no mistakes." in out and err == ""
    code, out, err = run("lessons", "--check", str(tmp_path / "missing.yaml"))
    assert code == 2 and "No such file" in err


def test_the_check_command_as_a_process():
    """The exit code a shell sees (python -m gearcore.cli, as a teacher would run it)."""
    proc = subprocess.run([sys.executable, "-m", "gearcore.cli", "lessons", "--check", "-"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "No such file" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "gearcore.cli", "lessons", "--check",
                           str(ROOT / "gearcore" / "studies" / "data" / "lessons.yaml")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "13 lessons" in proc.stdout


def test_judge_decides_direction_and_range():
    d = {"kind": "direction", "tolerance": 0.01,
         "choices": [{"key": k, "label": k} for k in ("higher", "lower", "same")]}
    assert L.judge(d, "higher", 0.98, 0.95) == (True, "higher")
    assert L.judge(d, "same", 0.955, 0.95) == (True, "same")
    assert L.judge(d, "higher", 0.90, 0.95) == (False, "lower")
    r = {"kind": "range", "choices": [{"key": "0", "label": "", "min": float("-inf"), "max": 1.5},
                                      {"key": "1", "label": "", "min": 1.5, "max": float("inf")}]}
    assert L.judge(r, "1", 3.0) == (True, "1") and L.judge(r, "1", 1.0) == (False, "0")


def test_numbers_written_as_exponents_are_numbers():
    text = GOOD.replace("{C_s: 50}", "{C: 2e9}")
    assert L.load_text(text)[0]["task"]["change"]["params"] == {"C": 2e9}
