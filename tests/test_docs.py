"""The documentation: every Markdown link leads to a file of the repository (and to a
heading of it, where it names one), the README is a short quickstart that leads to every
page of ``docs/``, and its two set-up commands are the ones CI runs."""

from __future__ import annotations

import re
from pathlib import Path

from conftest import NOT_SOURCES

REPO = Path(__file__).resolve().parents[1]
SKIP = NOT_SOURCES | {".test"}
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation but ``-`` and ``_``
    dropped, spaces as ``-``."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    out, fence = set(), False
    for ln in path.read_text(encoding="utf-8").splitlines():
        if ln.startswith("```"):
            fence = not fence
        elif not fence and re.match(r"#{1,6} ", ln):
            out.add(_slug(ln.lstrip("#")))
    return out


def broken_links(root: Path) -> list[str]:
    """``file: target`` of every relative link of a Markdown file under ``root`` that is
    not a file (or folder) inside ``root``, or names a heading the file does not have."""
    bad = []
    for md in sorted(root.rglob("*.md")):
        rel = md.relative_to(root)
        if SKIP & set(rel.parts) or "comtest" in rel.parts:
            continue
        for target in LINK.findall(md.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            name, _, anchor = target.partition("#")
            dest = (md.parent / name).resolve() if name else md
            if not (dest.is_relative_to(root.resolve()) and dest.exists()):
                bad.append(f"{rel}: {target}")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{rel}: {target} (no such heading)")
    return bad


def test_every_link_of_the_docs_leads_somewhere():
    assert broken_links(REPO) == []


def test_a_broken_link_is_found(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text("# A page\n\n## Its part\n")
    (tmp_path / "README.md").write_text(
        "[ok](docs/a.md) [part](docs/a.md#its-part) [web](https://example.org)\n"
        "[gone](docs/b.md) [no part](docs/a.md#other) [out](../elsewhere.md)\n"
    )
    assert broken_links(tmp_path) == [
        "README.md: docs/b.md",
        "README.md: docs/a.md#other (no such heading)",
        "README.md: ../elsewhere.md",
    ]


def test_the_readme_is_a_quickstart_that_leads_to_every_page():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(readme.encode()) <= 12 * 1024
    linked = set(LINK.findall(readme))
    pages = {f"docs/{p.name}" for p in (REPO / "docs").glob("*.md")}
    assert pages <= linked, pages - linked
    for heading in ("Prerequisites", "Set up and run", "Your own data", "On a cluster"):
        assert f"\n## {heading}\n" in readme, heading
    assert "snakemake --report" in readme


def test_the_readmes_test_command_is_what_ci_runs():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    ci = (REPO / ".ci" / "run").read_text()
    venv = "python3 -m venv .venv && . .venv/bin/activate && "
    assert f"{venv}pip install -e '.[workflow]' && snakemake -c2" in readme
    assert f"{venv}pip install -e '.[test]' && pytest" in readme
    assert "pip install --quiet -e '.[test]' && pytest" in ci
