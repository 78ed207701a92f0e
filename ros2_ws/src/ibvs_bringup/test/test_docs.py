"""The README stays short and every relative link of the README, the docs pages and the package READMEs works."""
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


def test_every_package_has_a_readme_and_the_readme_names_it():
    packages = sorted(p.parent.name for p in (ROOT / "ros2_ws" / "src").glob("*/package.xml"))
    readme = (ROOT / "README.md").read_text()
    for package in packages:
        assert (ROOT / "ros2_ws" / "src" / package / "README.md").is_file(), package
        assert f"[`{package}`]" in readme, package
