"""Summarise a mutmut run (``mutants/**/*.meta``): the score per module and every surviving
mutant by function, as markdown. Run by ``tools/mutation.sh``; the reading of the survivors is
in docs/mutation.md."""

from __future__ import annotations

import collections
import json
import subprocess
import sys
from pathlib import Path

STATUS = {1: "killed", 3: "killed", -24: "timeout", 0: "survived", 5: "no tests", 33: "no tests", 34: "skipped",
          35: "suspicious", 36: "timeout", 37: "killed", 24: "timeout", 152: "timeout", 255: "timeout", -11: "segfault",
          -9: "segfault", None: "not checked"}


def main(root="mutants") -> int:
    per_module = collections.defaultdict(collections.Counter)
    survivors = collections.defaultdict(list)
    for meta in sorted(Path(root).rglob("*.py.meta")):
        module = str(meta.relative_to(Path(root) / "src")).removesuffix(".py.meta").replace("/", ".")
        for key, code in json.loads(meta.read_text())["exit_code_by_key"].items():
            status = STATUS.get(code, f"exit {code}")
            per_module[module][status] += 1
            if status in ("survived", "no tests", "timeout", "suspicious"):
                func = key.split("__mutmut_")[0].split(".")[-1].replace("xǁ", "").replace("ǁ", ".").lstrip("x_")
                survivors[module].append((func, key, status))
    total = collections.Counter()
    for c in per_module.values():
        total.update(c)
    killed = total["killed"] + total["timeout"]
    tested = sum(total.values()) - total["not checked"] - total["skipped"]
    print("# Mutation testing: the run\n")
    print("Written by `tools/mutation_report.py` after `bash tools/mutation.sh` (mutmut 3.8.1 over "
          "`src/camless_fmu/physics/`, the FMU-free tests). A timeout counts as killed.\n")
    print(f"**{killed} of {tested} mutants killed ({100 * killed / max(tested, 1):.1f} %)**; "
          f"{total['survived']} survived, {total['no tests']} not reached by any of the tests.\n")
    print("| module | mutants | killed | survived | no tests | score |")
    print("|---|---|---|---|---|---|")
    for module, c in sorted(per_module.items()):
        n = sum(c.values()) - c["not checked"] - c["skipped"]
        if not n:
            continue
        k = c["killed"] + c["timeout"]
        print(f"| `{module}` | {n} | {k} | {c['survived']} | {c['no tests']} | {100 * k / n:.0f} % |")
    print("\n## Survivors by function\n")
    for module, items in sorted(survivors.items()):
        counts = collections.Counter((f, s) for f, _, s in items)
        print(f"* `{module}`: " + ", ".join(f"`{f}` {n}{'' if s == 'survived' else f' ({s})'}"
                                             for (f, s), n in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
