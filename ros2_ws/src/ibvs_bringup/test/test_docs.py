"""The README stays short and every relative link of the README, the docs pages and the package READMEs works,
down to its anchor."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[4]
PAGES = [ROOT / "README.md", ROOT / "firmware" / "README.md", *sorted((ROOT / "docs").glob("*.md")),
         *sorted((ROOT / "ros2_ws" / "src").glob("*/README.md"))]


def test_the_readme_is_at_most_200_lines():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(page):
    broken = [target for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text())
              if not target.startswith(("http://", "https://")) and not (page.parent / target).exists()]
    assert not broken, broken


def heading_anchors(page: Path) -> set[str]:
    """The anchors GitHub gives the page's headings: lower case, punctuation dropped, spaces to hyphens, a
    repeated heading numbered."""
    anchors, seen, fenced = set(), {}, False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fenced = not fenced
        heading = None if fenced else re.match(r"#{1,6} (.*)", line)
        if heading:
            anchor = re.sub(r"[^\w\- ]", "", heading.group(1).strip().lower()).replace(" ", "-")
            anchors.add(f"{anchor}-{seen[anchor]}" if anchor in seen else anchor)
            seen[anchor] = seen.get(anchor, 0) + 1
    return anchors


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_anchors_name_a_heading(page):
    broken = [f"{target}#{anchor}" for target, anchor in re.findall(r"\]\(([^)#\s]*)#([^)\s]+)\)", page.read_text())
              if not target.startswith(("http://", "https://")) and (page.parent / target).suffix in (".md", "")
              and anchor not in heading_anchors(page.parent / target if target else page)]
    assert not broken, broken


def test_every_package_has_a_readme_and_the_readme_names_it():
    packages = sorted(p.parent.name for p in (ROOT / "ros2_ws" / "src").glob("*/package.xml"))
    readme = (ROOT / "README.md").read_text()
    for package in packages:
        assert (ROOT / "ros2_ws" / "src" / package / "README.md").is_file(), package
        assert f"[`{package}`]" in readme, package
