"""Records, in a workflow test, what each Snakemake script job imports.

Put this folder on PYTHONPATH and set HEADSWAY_IMPORT_LOG to a folder: every process
appends one line ``rule<TAB>module`` per first import of a ``headsway`` module (and of
scipy, pandas, matplotlib, numba: the heavy libraries the import budget is about), forked
workers included.  Only the workflow's jobs are recorded: a script job's ``__main__``
holds the ``snakemake`` object of the preamble, a shell job runs ``headsway stage RULE``
(the stages are named after their rules).
"""

import os
import sys

_LOG = os.environ.get("HEADSWAY_IMPORT_LOG")
_WATCH = ("headsway", "scipy", "pandas", "matplotlib", "numba")


class _Recorder:
    def find_spec(self, name, path=None, target=None):
        top = name.split(".", 1)[0]
        if top in _WATCH and (top == "headsway" or "." not in name):
            sm = getattr(sys.modules.get("__main__"), "snakemake", None)
            rule = getattr(sm, "rule", None)
            if rule is None and sys.argv[1:2] == ["stage"] and len(sys.argv) > 2:
                rule = sys.argv[2]
            if rule:
                with open(os.path.join(_LOG, f"{os.getpid()}.tsv"), "a") as f:
                    f.write(f"{rule}\t{name}\n")
        return None


if _LOG:
    sys.meta_path.insert(0, _Recorder())
