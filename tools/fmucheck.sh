#!/usr/bin/env bash
# The FMU Compliance Checker's default run (the FMI cross-check's reference tool) on every FMU:
#   FMUCHECK=/path/to/fmuCheck.linux64 bash tools/fmucheck.sh [fmus] [docs/results/fmucheck.txt]
# The checker is built from its public sources (modelica-tools/FMUComplianceChecker with FMIL
# 2.0.3, modelon-community/fmi-library) with CMake; it is not part of this project.
# FMUCHECK_REV names the checker's revision in the output.
set -u
FMUCHECK=${FMUCHECK:?set FMUCHECK to the fmuCheck binary}
FMUS=${1:-fmus}
OUT=${2:-docs/results/fmucheck.txt}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
status=0
shopt -s nullglob
fmus=("$FMUS"/*.fmu)
if [ ${#fmus[@]} -eq 0 ]; then
  echo "no .fmu in $FMUS (build them first: camless-fmu build)" >&2
  exit 1
fi
{
  echo "FMU Compliance Checker ${FMUCHECK_REV:-}, default run of each FMU:"
  echo "stop time and step from the default experiment (500 steps), no input file, no options."
  echo
} > "$OUT"
for f in "${fmus[@]}"; do
  path="$(cd "$(dirname "$f")" && pwd)/$(basename "$f")"     # absolute: the checker runs in $tmp
  ( cd "$tmp" && "$FMUCHECK" "$path" > result.csv 2> log.txt )
  rc=$?
  summary=$(grep -E "^\s+[0-9]+ Warning\(s\)|^\s+[0-9]+ Error\(s\)" "$tmp/log.txt" | tail -2 | tr -s ' \t' ' ' | tr '\n' ';')
  rows=$(($(wc -l < "$tmp/result.csv") - 1))
  {
    echo "$(basename "$f"): exit $rc,$summary $rows result rows"
    grep -E "\[(WARNING|ERROR|FATAL)\]" "$tmp/log.txt" | head -5
  } >> "$OUT"
  [ "$rc" -eq 0 ] || status=1
done
cat "$OUT"
exit $status
