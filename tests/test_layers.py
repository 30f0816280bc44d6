"""The layer contract of ARCHITECTURE.md, machine-checked: a module of ``src/headsway``
imports only from its own layer or the layers below it, imports inside functions
included; the table of layers is read from ARCHITECTURE.md itself, so the map and the
check cannot drift apart."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from conftest import NOT_SOURCES

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "src" / "headsway"
#: the package's own entry files, above every layer
ENTRY = {"__init__", "__main__"}


def _rows(text: str) -> list[list[str]]:
    part = text.split("## The layers, lowest first", 1)[1].split("\n## ", 1)[0]
    return [
        ln.split("|") for ln in part.splitlines() if ln.startswith("|") and "`" in ln.split("|")[2]
    ]


def layers(text: str) -> dict[str, int]:
    """Subpackage (top-level name under ``headsway``) -> its layer's rank (0 lowest), from
    the table under "The layers, lowest first"."""
    out: dict[str, int] = {}
    for rank, cells in enumerate(_rows(text)):
        for name in re.findall(r"`([\w/]+)`", cells[2]):
            out[name.rstrip("/")] = rank
    return out


def owners(text: str) -> dict[str, str]:
    """Subpackage -> the table's text of what its modules own."""
    out = {}
    for cells in _rows(text):
        for name in re.findall(r"`([\w/]+)`", cells[2]):
            out[name.rstrip("/")] = cells[3]
    return out


def _module(path: Path, root: Path) -> list[str]:
    """Dotted parts of a file's module under the package (``report/summary.py`` ->
    ``['report', 'summary']``, ``report/__init__.py`` -> ``['report']``)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def imports(path: Path, root: Path) -> list[tuple[int, str]]:
    """``(line, top-level module under headsway)`` of every import in a file, at any
    depth (functions, classes, conditionals)."""
    here = _module(path, root)
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "headsway" and "." in a.name:
                    out.append((node.lineno, a.name.split(".")[1]))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here if is_pkg else here[:-1]
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                target = [*base, *(node.module.split(".") if node.module else [])]
                if target:
                    out.append((node.lineno, target[0]))
                else:  # "from . import x" at the top: x is a module
                    out += [(node.lineno, a.name) for a in node.names]
            elif node.module and node.module.split(".")[0] == "headsway":
                mod = node.module.split(".")
                if len(mod) > 1:
                    out.append((node.lineno, mod[1]))
                else:
                    out += [(node.lineno, a.name) for a in node.names]
    return out


def violations(root: Path, rank: dict[str, int]) -> list[str]:
    """Every import of a higher layer, and every module the table does not name."""
    bad = []
    for path in sorted(root.rglob("*.py")):
        mod = _module(path, root)
        own = mod[0] if mod else "__init__"
        if path.parent == root and path.stem in ENTRY:
            continue
        if own not in rank:
            bad.append(
                f"{path.relative_to(root)}: module {own!r} is in no layer of ARCHITECTURE.md"
            )
            continue
        for line, target in imports(path, root):
            if target == "__version__":
                continue
            if target not in rank:
                bad.append(f"{path.relative_to(root)}:{line} imports {target!r}, in no layer")
            elif rank[target] > rank[own]:
                bad.append(
                    f"{path.relative_to(root)}:{line}: {own} (layer {rank[own]}) imports "
                    f"{target} (layer {rank[target]}), a higher layer"
                )
    return bad


def test_every_module_imports_only_its_own_layer_or_lower():
    rank = layers((REPO / "ARCHITECTURE.md").read_text())
    assert len(set(rank.values())) >= 8 and {"formats", "report", "adapters"} <= set(rank)
    assert violations(PKG, rank) == []


def test_the_tree_is_the_map():
    """Every module of the package lives in a subpackage of the table (at least six), and
    the table names every module of each subpackage with what it owns."""
    text = (REPO / "ARCHITECTURE.md").read_text()
    rank, owns = layers(text), owners(text)
    subpackages = {p.parent.name for p in PKG.glob("*/__init__.py")}
    assert len(subpackages) >= 6 and subpackages == set(rank), (subpackages, set(rank))
    loose = sorted(p.name for p in PKG.glob("*.py") if p.stem not in ENTRY)
    assert loose == [], f"modules outside a subpackage: {loose}"
    for sub in sorted(subpackages):
        for path in sorted((PKG / sub).rglob("*.py")):
            if path.name == "__init__.py":
                continue
            # a module of a nested folder (adapters/stages/) is named by its folder
            name = path.relative_to(PKG / sub).parts[0].removesuffix(".py")
            assert re.search(rf"`({sub}\.)?{re.escape(name)}`", owns[sub]), (
                f"{sub}/{path.name} is not named in ARCHITECTURE.md's row of {sub}/"
            )


def test_the_check_finds_an_upward_import_also_inside_a_function(tmp_path):
    """An added upward import fails, at the top of a module or inside a function, written
    relative or absolute; an import of the same or a lower layer passes."""
    rank = {"io": 0, "frf": 1, "report": 2, "config": 3}
    root = tmp_path / "headsway"
    (root / "report").mkdir(parents=True)
    (root / "io.py").write_text("X = 1\n")
    (root / "frf.py").write_text("from .io import X\n")
    (root / "config.py").write_text("from .report import page\n")
    (root / "report" / "__init__.py").write_text("from ..frf import X\nfrom . import page\n")
    (root / "report" / "page.py").write_text("def f():\n    return 1\n")
    assert violations(root, rank) == []
    (root / "report" / "page.py").write_text("def f():\n    from ..config import build\n")
    (root / "frf.py").write_text("import headsway.report.page\n")
    bad = violations(root, rank)
    assert len(bad) == 2, bad
    assert any("report/page.py:2: report (layer 2) imports config (layer 3)" in b for b in bad)
    assert any("frf.py:1: frf (layer 1) imports report" in b for b in bad)
    (root / "new.py").write_text("")
    assert any("module 'new' is in no layer" in b for b in violations(root, rank))


def test_the_docs_stand_alone():
    """The repository's conventions are its own (docs/conventions.md): no file names the
    notes the project was given, and every relative path of the docs and the code
    (``../x``) is a file of the repository."""
    skip = NOT_SOURCES
    suffixes = (".py", ".md", ".yaml", ".yml", ".smk", ".toml", ".rst", ".txt", "")
    bad = []
    for p in REPO.rglob("*"):
        rel = p.relative_to(REPO)
        if skip & set(rel.parts) or any(x.endswith(".egg-info") for x in rel.parts):
            continue
        if not p.is_file() or p.suffix not in suffixes:
            continue
        try:
            text = p.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        if "MODEL_" + "NOTES" in text:  # spelt apart: this file names it to look for it
            bad.append(f"{rel}: names the model notes")
        if p.suffix == ".py" and rel.parts[0] not in ("src", "workflow"):
            continue  # the tests write such paths on purpose (names that would escape)
        for m in re.finditer(r"(?<![\w./])(?:\.\./)+[\w.-]+", text):
            target = (p.parent / m.group(0)).resolve()
            if not (target.is_relative_to(REPO.resolve()) and target.exists()):
                bad.append(f"{rel}: {m.group(0)} is not a file of the repository")
    assert bad == []
    text = (REPO / "docs" / "conventions.md").read_text()
    for n in range(1, 10):
        assert f"\n## {n}. " in text, n
