"""The README and docs link only files that the repository holds."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def _relative_links(md: Path) -> list[str]:
    return [t for t in LINK.findall(md.read_text()) if not re.match(r"[a-z]+:", t)]


def test_link_finder():
    assert LINK.findall("see [a](docs/x.md#y) and [b](https://e.org) ![c](f.png)") == [
        "docs/x.md",
        "https://e.org",
        "f.png",
    ]


def test_markdown_links_resolve_inside_the_repository():
    pages = [ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "models").rglob("*.md")]
    broken = []
    for md in pages:
        for target in _relative_links(md):
            path = (md.parent / target).resolve()
            if not path.exists() or ROOT not in path.parents:
                broken.append(f"{md.relative_to(ROOT)} -> {target}")
    assert not broken, broken
