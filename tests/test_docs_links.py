"""Every relative link of README.md and docs/*.md (pages and images) names a file that exists,
inside the repository."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
"""An inline markdown link or image, ``[text](target)`` / ``![alt](target "title")``."""


def prose(text: str) -> str:
    """The text without fenced code blocks and inline code spans (links there are not links)."""
    text = re.sub(r"(?ms)^```.*?^```[^\n]*$", "", text)
    return re.sub(r"`[^`\n]*`", "", text)


def relative_links(path: Path) -> list[str]:
    links = LINK.findall(prose(path.read_text(encoding="utf-8")))
    return [link for link in links
            if not re.match(r"[a-z][a-z0-9+.-]*:", link, flags=re.I) and not link.startswith("#")]


def test_the_documents_have_links():
    assert sum(len(relative_links(path)) for path in DOCUMENTS) > 20


@pytest.mark.parametrize("path", DOCUMENTS, ids=[p.relative_to(ROOT).as_posix() for p in DOCUMENTS])
def test_every_relative_link_resolves(path):
    broken = []
    for link in relative_links(path):
        target = (path.parent / link.split("#", 1)[0]).resolve()
        if ROOT.resolve() not in target.parents or not target.exists():
            broken.append(link)
    assert not broken, f"{path.relative_to(ROOT)}: {broken}"
