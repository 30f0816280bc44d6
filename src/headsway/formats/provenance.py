"""Which package code a piece of code runs, and content hashes of it.

A workflow job runs one stage function; its outputs are stale when any package code that
function can reach changes.  :func:`code_closure` finds that code by static analysis of
the package's source with :mod:`ast`, at the level of top-level names:

* importing a module runs its module-level statements, so every import at module level
  (outside function and class bodies) is followed, whole;
* using a top-level function, class or constant of a module follows the imports inside
  its body (``from .fitting import fit_trial`` inside a function included) and the
  module's other top-level names it refers to, recursively;
* ``import headsway.x`` or ``from . import x`` follows module ``x`` whole (every
  top-level name).

A module's *content* is hashed whole: editing any line of ``model/fitting.py`` reruns
every rule that can reach anything in it, and nothing else.  A subpackage (a folder with
``__init__.py``) is a module of its own: its ``__init__.py`` and the data files beside
it (templates and style sheets, not its modules or subpackages), so folders cost
nothing: importing ``headsway.model.fitting`` runs ``headsway/__init__.py`` and
``headsway/model/__init__.py`` first, which count, and nothing else of the folder.  The
analysis cannot see imports built from strings (``importlib.import_module(name)``); the
package has one, the stage runner's import of a stage's module
(``headsway.adapters.stages.<stage>``), which :func:`stage_entries` states, and the
workflow's test records what each job really imported and checks it against this
closure.

:func:`data_fingerprints` does the same for data: each raw file's content, hashed once
per version of the file and cached, so that data rerun by content, not by date.

Standard library only at module level: the workflow's start-up imports this module.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
from collections.abc import Iterable
from functools import cache
from pathlib import Path

__all__ = [
    "PACKAGE",
    "code_closure",
    "code_hash",
    "data_fingerprints",
    "data_hash",
    "package_hash",
    "script_entries",
    "stage_entries",
]

PACKAGE = "headsway"
_ROOT = Path(__file__).resolve().parents[1]  # the package, not this subpackage
_ALL = "*"  # a whole module
_IMPORT = "<import>"  # the module-level statements only


def _module_path(root: Path, module: str) -> Path | None:
    """Source file of ``headsway.a.b`` (a package's ``__init__.py``), or None."""
    parts = module.split(".")[1:]
    base = root.joinpath(*parts) if parts else root
    if base.is_dir() and (base / "__init__.py").exists():
        return base / "__init__.py"
    f = base.with_suffix(".py")
    return f if parts and f.exists() else None


def _resolve(module: str, level: int, name: str | None, is_package: bool) -> str | None:
    """Absolute module of an import inside ``module`` (None: not this package)."""
    if level == 0:
        return name if name and (name == PACKAGE or name.startswith(PACKAGE + ".")) else None
    base = module.split(".")
    base = base if is_package else base[:-1]
    if level > 1:
        base = base[: -(level - 1)]
    return ".".join(base + ([name] if name else []))


class _Module:
    """The import edges of one module: at module level, and per top-level name."""

    def __init__(self, root: Path, module: str, path: Path) -> None:
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        self.is_package = path.name == "__init__.py"
        self.module = module
        self.root = root
        self.top: dict[str, list[ast.AST]] = {}
        self.module_edges: set[tuple[str, str]] = set()
        self._edge_cache: dict[str, frozenset[tuple[str, str]]] = {}
        for node in tree.body:
            names = self._bound(node)
            if isinstance(node, ast.Import | ast.ImportFrom):
                self.module_edges |= self._edges(node)
            elif names:
                for n in names:
                    self.top.setdefault(n, []).append(node)
                # the statement runs at import: its own imports (not those in function
                # bodies) and the top-level names it calls
                if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    self.module_edges |= self._edges_in(node, bodies=False)
            else:
                self.module_edges |= self._edges_in(node, bodies=True)

    @staticmethod
    def _bound(node: ast.AST) -> list[str]:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            return [node.name]
        if isinstance(node, ast.Assign):
            return [t.id for t in node.targets if isinstance(t, ast.Name)]
        if isinstance(node, ast.AnnAssign | ast.AugAssign) and isinstance(node.target, ast.Name):
            return [node.target.id]
        return []

    def _edges(self, node: ast.Import | ast.ImportFrom) -> set[tuple[str, str]]:
        out = set()
        if isinstance(node, ast.Import):
            for a in node.names:
                m = _resolve(self.module, 0, a.name, self.is_package)
                if m:
                    out.add((m, _ALL))
            return out
        m = _resolve(self.module, node.level, node.module, self.is_package)
        if not m:
            return out
        for a in node.names:
            sub = f"{m}.{a.name}"
            if _module_path(self.root, sub) is not None:
                out.add((sub, _ALL))  # ``from . import x``: a module
            else:
                out.add((m, a.name))
        return out

    def _edges_in(self, node: ast.AST, bodies: bool) -> set[tuple[str, str]]:
        """Imports inside ``node`` and reads of this module's top-level names (a name a
        function binds itself, a parameter say, is its own); with ``bodies`` false,
        function bodies (which do not run at import) are skipped."""
        out: set[tuple[str, str]] = set()
        stack: list[tuple[ast.AST, frozenset[str]]] = [(node, frozenset())]
        while stack:
            n, local = stack.pop()
            if isinstance(n, ast.Import | ast.ImportFrom):
                out |= self._edges(n)
            elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load) and n.id not in local:
                out.add((self.module, n.id))
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                if not bodies and n is not node:
                    continue
                local = local | _local_names(n)
            stack.extend((c, local) for c in ast.iter_child_nodes(n))
        return out

    def edges(self, name: str) -> set[tuple[str, str]]:
        """What using top-level ``name`` can reach (its import edges and names);
        computed once per name (the workflow's start-up asks for every rule's)."""
        if name not in self._edge_cache:
            self._edge_cache[name] = frozenset(self._name_edges(name))
        return set(self._edge_cache[name])

    def _name_edges(self, name: str) -> set[tuple[str, str]]:
        if name == _ALL:
            out = set(self.module_edges)
            for n in self.top:
                out.add((self.module, n))
            return out
        out = set()
        for node in self.top.get(name, ()):
            out |= self._edges_in(node, bodies=True)
        # names that are not defined here (builtins, imported names) lead nowhere more
        return {(m, n) for m, n in out if m != self.module or n in self.top or n == _ALL}


def _local_names(fn: ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda) -> frozenset[str]:
    """Names a function binds: its parameters, assignments, loop and ``with`` targets,
    imports (not those of nested functions, which bind their own)."""
    a = fn.args
    names = {x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)}
    names |= {x.arg for x in (a.vararg, a.kwarg) if x is not None}
    body = fn.body if isinstance(fn.body, list) else [fn.body]
    stack = list(body)
    while stack:
        n = stack.pop()
        if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            names.add(n.id)
        elif isinstance(n, ast.Import | ast.ImportFrom):
            names |= {(x.asname or x.name).split(".")[0] for x in n.names}
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef | ast.Lambda):
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                names.add(n.name)
            continue
        stack.extend(ast.iter_child_nodes(n))
    return frozenset(names)


@cache
def _parse(root: Path, module: str, mtime_ns: int) -> _Module:
    return _Module(root, module, _module_path(root, module))  # type: ignore[arg-type]


def _load(root: Path, module: str) -> _Module | None:
    p = _module_path(root, module)
    return None if p is None else _parse(root, module, p.stat().st_mtime_ns)


def _parents(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def code_closure(entries: Iterable[tuple[str, str]], root: str | Path | None = None) -> set[str]:
    """The package modules that code using ``entries`` can import.

    Parameters
    ----------
    entries
        ``(module, name)`` pairs, e.g. ``("headsway.adapters.stages", "fit")``; name ``"*"``
        means the whole module.
    root
        The package's folder (default: this package's).

    Returns
    -------
    set of str
        Absolute module names, the package itself and every parent package included
        (importing ``headsway.x`` runs ``headsway/__init__.py`` first).
    """
    root = Path(root).resolve() if root else _ROOT
    seen: set[tuple[str, str]] = set()
    modules: set[str] = set()
    todo = list(entries)
    while todo:
        key = todo.pop()
        if key in seen:
            continue
        seen.add(key)
        mod_name, name = key
        mod = _load(root, mod_name)
        if mod is None:
            raise ValueError(f"{mod_name}: no such module in {root}")
        if mod_name not in modules:
            modules.add(mod_name)
            todo.extend((p, _IMPORT) for p in _parents(mod_name))
            todo.extend(mod.module_edges)
        if name == _IMPORT:
            continue
        if name != _ALL and name not in mod.top and _load(root, f"{mod_name}.{name}"):
            todo.append((f"{mod_name}.{name}", _ALL))  # ``from headsway import x``
        else:
            todo.extend(mod.edges(name))
    return modules


def source_digest(root: str | Path | None = None) -> str:
    """SHA-256 over the path and content of every module (``.py`` file) of the package:
    what every :func:`code_closure` depends on (reading the files costs milliseconds,
    analysing them a second)."""
    root = Path(root).resolve() if root else _ROOT
    h = hashlib.sha256()
    for f in sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts):
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()


class ClosureCache:
    """:func:`code_closure` with its answers kept in a JSON file, valid while the
    package's modules keep their contents (:func:`source_digest`): a workflow's start
    analyses the package once per version of its code, not once per start (every
    Snakemake of a cluster job reads the Snakefile again).

    ``closure(entries)`` answers as :func:`code_closure`; ``save()`` writes the file
    (atomically) when an answer was new.  A file that cannot be read, or one of other
    code, is ignored and replaced."""

    def __init__(self, path: str | Path, root: str | Path | None = None):
        self.path = Path(path)
        self.root = Path(root).resolve() if root else _ROOT
        self.digest = source_digest(self.root)
        self._answers: dict[str, list[str]] = {}
        self._new = False
        try:
            kept = json.loads(self.path.read_text(encoding="utf-8"))
            if kept.get("source_digest") == self.digest:
                self._answers = dict(kept["closures"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            pass

    def closure(self, entries: Iterable[tuple[str, str]]) -> set[str]:
        entries = sorted(set(entries))
        key = json.dumps(entries)
        if key not in self._answers:
            self._answers[key] = sorted(code_closure(entries, self.root))
            self._new = True
        return set(self._answers[key])

    def save(self) -> None:
        from .files import atomic_write

        if not self._new:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(self.path) as f:
            json.dump({"source_digest": self.digest, "closures": self._answers}, f, sort_keys=True)
        self._new = False


def _files(root: Path, module: str) -> list[Path]:
    p = _module_path(root, module)
    if p is None:
        raise ValueError(f"{module}: no such module in {root}")
    if p.name != "__init__.py":
        return [p]
    # a package's own files: its ``__init__`` and the data beside it (templates, style
    # sheets), not its modules or subpackages, which are modules of their own
    own = [p]
    for here, dirs, names in os.walk(p.parent):
        d = Path(here)
        # a subpackage is not walked into: its files are its own
        dirs[:] = [n for n in dirs if n != "__pycache__" and not (d / n / "__init__.py").exists()]
        own += [d / n for n in names if not n.endswith((".py", ".pyc"))]
    return sorted(own)


def code_hash(
    modules: Iterable[str], root: str | Path | None = None, extra: Iterable[str | Path] = ()
) -> str:
    """SHA-256 (16 hex digits) over the names and contents of ``modules``' files (a
    subpackage with all its files) and of ``extra`` files, in a fixed order."""
    root = Path(root).resolve() if root else _ROOT
    h = hashlib.sha256()
    for m in sorted(set(modules)):
        for f in _files(root, m):
            h.update(f.relative_to(root).as_posix().encode() + b"\0")
            h.update(f.read_bytes())
    for f in extra:
        f = Path(f)
        h.update(f.name.encode() + b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def package_hash(root: str | Path | None = None) -> str:
    """SHA-256 (full) over every file of the package, for a report's provenance."""
    root = Path(root).resolve() if root else _ROOT
    h = hashlib.sha256()
    for f in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        if f.suffix in (".pyc", ".nbi", ".nbc"):
            continue
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()


def script_entries(path: str | Path) -> set[tuple[str, str]]:
    """The package names a script imports: ``from headsway.x import f`` gives
    ``("headsway.x", "f")``, ``import headsway.x`` the whole module."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"), str(path))
    out: set[tuple[str, str]] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            out |= {
                (a.name, _ALL)
                for a in n.names
                if a.name == PACKAGE or a.name.startswith(PACKAGE + ".")
            }
        elif isinstance(n, ast.ImportFrom) and n.level == 0 and n.module:
            if n.module == PACKAGE or n.module.startswith(PACKAGE + "."):
                out |= {(n.module, a.name) for a in n.names}
    return out


def stage_entries(stage: str) -> set[tuple[str, str]]:
    """The package names a ``headsway stage STAGE`` job runs: the command's dispatcher
    (its module-level code only: it loads a subcommand's module by name), the stage
    server's client and server (:mod:`headsway.adapters.zygote` and
    :mod:`headsway.adapters.zygote_server`, whole: a job is sent to it, or forked in it),
    the stage runner (:mod:`headsway.adapters.runner`, which imports the stage's module by
    name, invisibly to the analysis: hence this function) and the stage's function."""
    return {
        (f"{PACKAGE}.adapters.cli", _IMPORT),
        (f"{PACKAGE}.adapters.zygote", "*"),
        (f"{PACKAGE}.adapters.zygote_server", "*"),
        (f"{PACKAGE}.adapters.runner", "main"),
        (f"{PACKAGE}.adapters.stages.{stage}", stage),
    }


# ------------------------------------------------------------------ data files
#: Columns of the data-hash cache: a file version, then its fingerprint.
_CACHE_COLUMNS = ("path", "size", "mtime_ns", "ctime_ns", "inode", "device", "content", "data")


def _version(st) -> tuple[str, ...]:
    return tuple(str(x) for x in (st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino,
                                  st.st_dev))  # fmt: skip


def data_fingerprints(
    paths: Iterable[str | Path],
    cache: str | Path | None,
    compute=None,
    threads: int = 2,
) -> dict:
    """The content fingerprints (:class:`headsway.formats.fingerprint.Fingerprint`) of data
    files, each
    computed once per version of the file and kept in the ``cache`` file.

    A version is the file's size, modification and status-change times, inode and
    device: a file replaced by other content, even of the same size with its old
    modification time restored (``cp -p``, ``tar x``, ``rsync -a``, an unzip), has a new
    status-change time, which only the kernel sets; a touched file is read again and
    keeps its fingerprint.  So a warm start costs a ``stat`` per file.  ``compute``
    (default :func:`headsway.formats.fingerprint.fingerprint`) reads a file; files missing from the
    cache are read by ``threads`` threads (decompression and hashing release the GIL).  Keys of the
    result are the paths as given.
    """
    from concurrent.futures import ThreadPoolExecutor

    from .files import atomic_write
    from .fingerprint import Fingerprint
    from .fingerprint import fingerprint as default_compute

    compute = compute or default_compute
    paths = [str(p) for p in paths]
    cached: dict[str, tuple[tuple[str, ...], Fingerprint]] = {}
    cache = Path(cache) if cache is not None else None
    if cache is not None and cache.exists():
        for line in cache.read_text(encoding="utf-8").splitlines()[1:]:
            cells = line.split("\t")
            if len(cells) == len(_CACHE_COLUMNS):
                cached[cells[0]] = (tuple(cells[1:6]), Fingerprint(cells[6], cells[7]))
    out: dict[str, Fingerprint] = {}
    versions: dict[str, tuple[str, ...]] = {}
    todo = []
    for p in paths:
        key = os.path.abspath(p)
        versions[key] = v = _version(os.stat(p))
        hit = cached.get(key)
        if hit is not None and hit[0] == v:
            out[p] = hit[1]
        else:
            todo.append(p)
    if todo:
        with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
            for p, fp in zip(todo, pool.map(compute, todo), strict=True):
                out[p] = fp
                cached[os.path.abspath(p)] = (versions[os.path.abspath(p)], fp)
        if cache is not None:
            with atomic_write(cache) as f:
                f.write("\t".join(_CACHE_COLUMNS) + "\n")
                for k in sorted(cached):
                    if "\t" in k or "\n" in k:
                        continue  # not a cell of a table: read again next time
                    v, fp = cached[k]
                    f.write("\t".join((k, *v, fp.content, fp.data)) + "\n")
    return out


def data_hash(named: Iterable[tuple[str, str]]) -> str:
    """One hash of many files' content hashes (``(name, content hash)`` pairs, in
    order): what a report names as the data it was made from."""
    h = hashlib.blake2b(digest_size=16)
    for name, content in named:
        h.update(f"{name}\t{content}\n".encode())
    return h.hexdigest()
