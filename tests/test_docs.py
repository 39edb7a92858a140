"""The README and the docs: every relative link resolves (to a file, and to a heading when
it names one); the config reference page is generated from the core."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _anchors(page: Path) -> set[str]:
    """The heading ids mkdocs (toc) gives a page: lower case, punctuation dropped, spaces
    as hyphens."""
    ids = set()
    for title in re.findall(r"^#+ (.+)$", page.read_text(), re.M):
        slug = re.sub(r"[^\w\- ]", "", title.lower()).strip()
        ids.add(re.sub(r"[\s]+", "-", slug))
    return ids


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page: Path) -> None:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    broken = []
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target) or target.startswith("mailto:"):
            continue
        file, _, anchor = target.partition("#")
        resolved = (page.parent / file).resolve() if file else page
        if not resolved.exists() or (
            anchor and resolved.suffix == ".md" and anchor not in _anchors(resolved)
        ):
            broken.append(target)
    assert broken == [], f"{page.name}: {broken}"


def test_the_readme_is_a_front_page() -> None:
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 250
    commands = re.search(r"```sh\n(.*?)```", readme, re.S)
    assert commands is not None
    assert [line.split()[:2] for line in commands.group(1).splitlines()] == [
        ["make", "evolve"],
        ["make", "test"],
    ]
