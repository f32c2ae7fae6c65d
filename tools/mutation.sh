#!/usr/bin/env bash
# Mutation testing of the physics layer (the cores, the controllers, the parameter records)
# against the FMU-free tests listed in pyproject.toml [tool.mutmut]. Not part of CI: about half
# an hour on two cores. Writes docs/mutation.md (score, survivors per function) from the run.
#
#   bash tools/mutation.sh            # full run
#   JOBS=4 bash tools/mutation.sh     # more workers
set -euo pipefail
cd "$(dirname "$0")/.."
# 3.8.1: mutmut 3.3.1 reads pytest's item._nodeid, which pytest 9 (what the test extra installs) no
# longer has, and stops before the first mutant
python3 -m pip install --quiet "mutmut==3.8.1"
rm -rf mutants
# mutmut mutates the .py files: the compiled modules beside them (camless_fmu._compiled) must
# not be what the tests import
export CAMLESS_FMU_PURE=1
mutmut run --max-children "${JOBS:-2}" || true
python3 tools/mutation_report.py > docs/mutation-results.md
echo "wrote docs/mutation-results.md"
