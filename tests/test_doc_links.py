"""Links between the pages of docs/ and the README land on a heading that exists (six anchors of docs/errata.md
pointed at the controllers' old names, `fj_pd_` for `fjc_pd_*`). Anchors follow GitHub's rule: the heading in
lower case, punctuation dropped, spaces as hyphens."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def _anchors(text: str) -> set:
    out, fence = set(), False
    for line in text.splitlines():
        if line.startswith("```"):
            fence = not fence
        if fence:
            continue
        m = re.match(r"^#{1,6}\s+(.*?)\s*$", line)
        if m:
            out.add(re.sub(r"[^\w\- ]", "", m.group(1).lower()).replace(" ", "-"))
        out.update(re.findall(r'<a (?:name|id)="([^"]+)"', line))
    return out


def test_every_anchor_link_lands_on_a_heading():
    anchors = {p.name: _anchors(p.read_text(encoding="utf-8")) for p in PAGES}
    bad = []
    for p in PAGES:
        for target, anchor in re.findall(r"\]\(([\w./-]*\.md)?#([^)\s]+)\)", p.read_text(encoding="utf-8")):
            name = Path(target).name if target else p.name
            if name in anchors and anchor not in anchors[name]:
                bad.append(f"{p.relative_to(ROOT)} -> {name}#{anchor}")
    assert not bad, "links to headings that do not exist:\n" + "\n".join(bad)


def test_the_rule_finds_a_real_heading():
    """The check can fail: a heading's anchor is found, a made-up one is not."""
    a = _anchors("## 2. PD torque controller (paper eq. 8, Fig. A1) — `fjc_pd_*`\n")
    assert "2-pd-torque-controller-paper-eq-8-fig-a1--fjc_pd_" in a and "2-pd-torque-controller" not in a
