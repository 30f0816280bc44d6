"""Code closures and hashes (headsway.formats.provenance): on a hand-made package whose answer is
known, on the real stages, and the pairing of each rule's hash with its script."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from headsway.formats.provenance import (
    ClosureCache,
    code_closure,
    code_hash,
    package_hash,
    script_entries,
    stage_entries,
)

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src" / "headsway"


def _package(tmp_path: Path) -> Path:
    """A package ``headsway`` (the analysis is of that name) with known edges."""
    root = tmp_path / "headsway"
    (root / "sub" / "templates").mkdir(parents=True)
    files = {
        "__init__.py": '"""root"""\n',
        "base.py": "X = 1\n",
        "low.py": "from .base import X\n\ndef g():\n    return X\n",
        "heavy.py": "def h():\n    return 2\n",
        "lazy.py": "def only_here():\n    return 3\n",
        "stages": None,
        "stages.py": (
            "from .low import g\n"
            "\n"
            "def a():\n"
            "    from .heavy import h\n"
            "    return h() + _helper()\n"
            "\n"
            "def _helper():\n"
            "    from .lazy import only_here\n"
            "    return only_here()\n"
            "\n"
            "def b():\n"
            "    from . import sub\n"
            "    return g()\n"
            "\n"
            "class C:\n"
            "    def m(self):\n"
            "        from headsway.base import X\n"
            "        return X\n"
        ),
        "sub/__init__.py": "from ..base import X\n",
        "sub/templates/page.html": "<p>{{ x }}</p>\n",
    }
    for name, text in files.items():
        if text is not None:
            (root / name).write_text(text)
    return root


def _names(mods):
    return sorted(m.split(".", 1)[1] if "." in m else m for m in mods)


def _leaves(mods):
    """The last part of each module name (``headsway.data.raw`` -> ``raw``)."""
    return {m.rsplit(".", 1)[-1] for m in mods}


def test_closure_follows_function_bodies_module_level_and_subpackages(tmp_path):
    root = _package(tmp_path)
    # a: its own import, a helper it calls (and the helper's import), module-level imports
    assert _names(code_closure([("headsway.stages", "a")], root)) == [
        "base",
        "headsway",
        "heavy",
        "lazy",
        "low",
        "stages",
    ]
    # b: ``from . import sub`` is the whole subpackage, not heavy or lazy
    assert _names(code_closure([("headsway.stages", "b")], root)) == [
        "base",
        "headsway",
        "low",
        "stages",
        "sub",
    ]
    # a class: its methods' imports
    assert "heavy" not in _names(code_closure([("headsway.stages", "C")], root))
    # the whole module: every function
    assert {"heavy", "lazy", "sub"} <= set(_names(code_closure([("headsway.stages", "*")], root)))


def test_the_closure_cache_answers_from_its_file_until_a_module_changes(tmp_path):
    import json
    import os

    root = _package(tmp_path)
    path = tmp_path / "state" / "closures.json"
    entries = [("headsway.stages", "b")]
    first = ClosureCache(path, root)
    assert first.closure(entries) == code_closure(entries, root)
    first.save()
    # the next start answers from the file, without the analysis: a planted answer shows it
    kept = json.loads(path.read_text())
    (key,) = kept["closures"]
    kept["closures"][key] = ["planted"]
    path.write_text(json.dumps(kept))
    assert ClosureCache(path, root).closure(entries) == {"planted"}
    # a module's new content (heavy imported at module level by low): analysed again
    low = root / "low.py"
    low.write_text("from .base import X\nfrom .heavy import h\n\ndef g():\n    return X\n")
    os.utime(low, ns=(low.stat().st_atime_ns, low.stat().st_mtime_ns + 10**9))
    again = ClosureCache(path, root)
    assert "headsway.heavy" in again.closure(entries) == code_closure(entries, root)
    again.save()
    assert json.loads(path.read_text())["source_digest"] == again.digest != kept["source_digest"]
    # a file that is not the cache's: ignored and replaced
    path.write_text("{not json")
    broken = ClosureCache(path, root)
    assert broken.closure(entries) == code_closure(entries, root)
    broken.save()
    assert json.loads(path.read_text())["source_digest"] == again.digest


def test_hash_changes_with_exactly_the_closures_files(tmp_path):
    root = _package(tmp_path)
    mods_a = code_closure([("headsway.stages", "a")], root)
    mods_b = code_closure([("headsway.stages", "b")], root)
    ha, hb = code_hash(mods_a, root), code_hash(mods_b, root)
    (root / "heavy.py").write_text("def h():\n    return 3\n")
    assert code_hash(mods_a, root) != ha and code_hash(mods_b, root) == hb
    # a subpackage's data files are its code: a template edit reruns what uses it (b,
    # which imports sub) and nothing else (a)
    ha = code_hash(mods_a, root)
    (root / "sub" / "templates" / "page.html").write_text("<p>{{ y }}</p>\n")
    assert code_hash(mods_b, root) != hb and code_hash(mods_a, root) == ha
    assert code_hash(code_closure([("headsway.stages", "b")], root), root) != hb
    assert code_hash(mods_a, root) == code_hash(
        code_closure([("headsway.stages", "a")], root), root
    )


def test_a_subpackage_is_its_init_and_data_its_modules_are_their_own(tmp_path):
    """Folders cost nothing: a module of a subpackage is hashed alone, the subpackage's
    ``__init__`` and data files (not its modules, not a nested subpackage's files) are
    the subpackage, and importing a module of it reaches its ``__init__`` first."""
    root = _package(tmp_path)
    (root / "sub" / "one.py").write_text("def f():\n    return 1\n")
    (root / "sub" / "two.py").write_text("def g():\n    return 2\n")
    (root / "sub" / "deep").mkdir()
    (root / "sub" / "deep" / "__init__.py").write_text("")
    (root / "sub" / "deep" / "style.css").write_text("p {}\n")
    (root / "user.py").write_text("from .sub.one import f\n\ndef use():\n    return f()\n")
    mods = code_closure([("headsway.user", "use")], root)
    assert mods == {"headsway", "headsway.user", "headsway.sub", "headsway.sub.one",
                    "headsway.base"}  # fmt: skip
    h = code_hash(mods, root)
    for edit in ("sub/two.py", "sub/deep/style.css", "sub/deep/__init__.py"):
        (root / edit).write_text("# edited\n")
        assert code_hash(mods, root) == h, edit
    for edit in ("sub/one.py", "sub/__init__.py", "sub/templates/page.html"):
        (root / edit).write_text("# edited\n" + (root / edit).read_text())
        assert code_hash(mods, root) != h, edit
        h = code_hash(mods, root)


def test_package_hash_covers_every_file(tmp_path):
    root = _package(tmp_path)
    h = package_hash(root)
    (root / "sub" / "templates" / "page.html").write_text("changed\n")
    assert package_hash(root) != h


@pytest.mark.parametrize(
    "script,absent,present",
    [
        (
            "ingest",
            {"fitting", "simulation", "frf", "report", "figures", "parameters"},
            {"ingest", "raw"},
        ),
        ("angles", {"fitting", "report", "figures"}, {"angles", "alignment", "kinematics"}),
        ("frf", {"fitting", "ingest", "report", "figures"}, {"frf", "stimulus"}),
        (
            "fit",
            {"ingest", "raw", "report", "figures", "cohort"},
            {"fitting", "simulation", "parameters"},
        ),
        ("report", {"recovery", "alignment"}, {"report", "parameters", "tables"}),
        ("figure_frf", {"fitting", "ingest"}, {"figures", "design"}),
    ],
)
def test_each_stage_reaches_what_it_needs_and_not_more(script, absent, present):
    mods = _leaves(code_closure(_entries(script), SRC))
    assert present <= mods, present - mods
    assert not (absent & mods), absent & mods


def _entries(name: str) -> set[tuple[str, str]]:
    """What a rule's job runs: its script's imports, or a ``headsway stage`` command's."""
    path = REPO / "workflow" / "scripts" / f"{name}.py"
    return script_entries(path) if path.exists() else stage_entries(name)


def test_the_report_reaches_the_figures_colours_but_no_figures_code():
    """The report names the amplitudes' colours in a caption (figures.style, so a new
    colour reruns it), and draws nothing (a change to a figure does not)."""
    mods = code_closure(_entries("report"), SRC)
    assert "headsway.figures.style" in mods
    assert not {f"headsway.figures.{m}" for m in ("frf", "parameters", "population")} & mods


def test_a_stage_command_reaches_the_dispatcher_and_runner_but_not_the_tools():
    mods = _leaves(code_closure(stage_entries("ingest"), SRC))
    assert {"cli", "runner", "stages", "blas"} <= mods
    assert "tools" not in mods and "fitting" not in mods


def test_every_rule_hashes_the_code_it_runs():
    """A rule's ``code=code_of(...)`` names the script its ``script:`` runs, and a shell
    rule's ``code=stage_code(...)`` the stage its ``headsway stage`` command runs."""
    n = 0
    for f in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for block in re.split(r"\n(?=rule \w+:)", f.read_text()):
            m = re.search(r'script:\s*\n\s*"\.\./scripts/(\w+)\.py"', block)
            s = re.search(r'shell:\s*\n\s*"headsway stage (\w+) ', block)
            if m:
                codes = re.findall(r'code=code_of\("(\w+)"\)', block)
                assert codes == [m.group(1)], f"{f.name}: {block.splitlines()[0]}"
            elif s:
                codes = re.findall(r'code=stage_code\("(\w+)"\)', block)
                assert codes == [s.group(1)], f"{f.name}: {block.splitlines()[0]}"
                assert "code_of(" not in block
            else:
                continue
            n += 1
    assert n >= 21
