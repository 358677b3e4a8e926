"""The pictures the README and docs show exist, and each is one `make pictures` makes (docs/make_pictures.py), so
none is left from an older state of the code."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _pictures_module():
    spec = importlib.util.spec_from_file_location("make_pictures", ROOT / "docs" / "make_pictures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def shown_pictures() -> list[tuple[Path, Path]]:
    """(page, picture) for every Markdown image link of README.md and docs/*.md that points at a local file."""
    out = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+)", page.read_text()):
            if "://" not in target:
                out.append((page, (page.parent / target).resolve()))
    return out


def test_every_picture_shown_exists_and_is_made_by_make_pictures():
    made = set(_pictures_module().PICTURES)
    shown = shown_pictures()
    assert any(p.name == "report.png" for _, p in shown)  # the parser finds the README's pictures
    for page, picture in shown:
        assert picture.is_file(), f"{page.name} shows {picture}, which is missing: run make pictures"
        assert picture.parent == ROOT / "docs" and picture.name in made, (
            f"{page.name} shows {picture.name}, which docs/make_pictures.py does not make")
