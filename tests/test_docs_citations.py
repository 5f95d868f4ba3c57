"""The code's citations of the model's sections can be followed in docs/model.md.

docs/model.md carries the section numbers of the specification (MODEL.md 1-13, in
order); every "docs/model.md N" (or "section N", "sections N-M", "N, M") in gearcore/
must name one of them.
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = 13
_CITE = re.compile(r"docs/model\.md,? (?:sections? )?(\d+(?:\s*(?:-|–|,|and)\s*\d+)*)")


def _numbered_sections():
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    return [int(m.group(1)) for m in re.finditer(r"^## (\d+)\. ", text, flags=re.M)]


def test_docs_model_numbers_its_sections_as_the_specification():
    assert _numbered_sections() == list(range(1, SECTIONS + 1))


def test_every_citation_in_the_code_names_a_numbered_section():
    sections = set(_numbered_sections())
    cited, bad = 0, []
    for f in sorted((ROOT / "gearcore").rglob("*.py")):
        for m in _CITE.finditer(f.read_text(encoding="utf-8")):
            for n in re.findall(r"\d+", m.group(1)):
                cited += 1
                if int(n) not in sections:
                    bad.append(f"{f.relative_to(ROOT)}: {m.group(0)}")
    assert cited > 50  # the model's modules cite their sections
    assert not bad, bad


def test_the_code_cites_docs_model_not_the_specification_file():
    """MODEL.md is not in the repository; the code points readers at docs/model.md."""
    found = [f"{f.relative_to(ROOT)}" for f in sorted((ROOT / "gearcore").rglob("*.py"))
             if "MODEL.md" in f.read_text(encoding="utf-8")]
    assert not found, found
