#!/usr/bin/env bash
# fmusim, the Modelica Association's reference importer, on every FMU of both FMI versions with
# its default experiment, in a process without LD_PRELOAD, PYTHONHOME, PYTHONPATH or
# CAMLESS_FMU_PYTHON: the FMU finds its Python itself (the first python3 on PATH).
#   FMUSIM=/path/to/fmusim bash tools/fmusim.sh [fmus] [fmus/fmi3] [docs/results/fmusim.txt]
# fmusim is built from its public sources (modelica/Reference-FMUs v0.0.39, the last release that
# has it); it is not part of this project. Each FMU gets a line: fmusim's exit status and result
# rows for FMI 2.0 and 3.0, and whether the FMI 3.0 result is the FMI 2.0 one to the byte.
set -u
FMUSIM=${FMUSIM:?set FMUSIM to the fmusim binary}
FMI2=${1:-fmus}
FMI3=${2:-fmus/fmi3}
OUT=${3:-docs/results/fmusim.txt}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
status=0
shopt -s nullglob
fmus=("$FMI2"/*.fmu)
if [ ${#fmus[@]} -eq 0 ]; then
  echo "no .fmu in $FMI2 (build them first: camless-fmu build; camless-fmu build --fmi 3)" >&2
  exit 1
fi
python=$(env -u PYTHONHOME -u PYTHONPATH python3 -c \
  'import sys, numpy; print("Python", sys.version.split()[0], "with numpy", numpy.__version__)' 2>&1 | tail -1)
{
  echo "$("$FMUSIM" --version 2>&1 | head -1), co-simulation, the default experiment of each FMU, no other option;"
  echo "no LD_PRELOAD, PYTHONHOME, PYTHONPATH or CAMLESS_FMU_PYTHON; the first python3 on PATH: $python."
  echo
} > "$OUT"
for f2 in "${fmus[@]}"; do
  name=$(basename "$f2" .fmu)
  line="$name.fmu:"
  for v in 2 3; do
    f=$f2
    [ "$v" = 3 ] && f=$FMI3/$name.fmu
    if [ ! -f "$f" ]; then
      line="$line FMI 3.0: no $f;"
      status=1
      continue
    fi
    path="$(cd "$(dirname "$f")" && pwd)/$(basename "$f")"     # absolute: fmusim runs in $tmp
    ( cd "$tmp" && env -u LD_PRELOAD -u PYTHONHOME -u PYTHONPATH -u CAMLESS_FMU_PYTHON -u CAMLESS_FMU_PURE \
        "$FMUSIM" --interface-type cs --output-file "fmi$v.csv" "$path" > "log$v.txt" 2>&1 )
    rc=$?
    rows=0
    [ -f "$tmp/fmi$v.csv" ] && rows=$(($(wc -l < "$tmp/fmi$v.csv") - 1))
    line="$line FMI $v.0 exit $rc, $rows result rows;"
    [ "$rc" -eq 0 ] || { status=1; line="$line $(tail -1 "$tmp/log$v.txt");"; }
  done
  if [ -f "$tmp/fmi2.csv" ] && cmp -s "$tmp/fmi2.csv" "$tmp/fmi3.csv"; then
    line="$line FMI 3.0 result identical"
  else
    line="$line FMI 3.0 result differs"
    status=1
  fi
  echo "$line" >> "$OUT"
  rm -f "$tmp"/fmi?.csv
done
cat "$OUT"
exit $status
