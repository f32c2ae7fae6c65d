"""The figures in the documents are those of the recorded runs.

The reports (``camless-fmu report NAME``) and the benchmark (``python benchmarks/bench.py
--docs``) write their tables, and the sentences that quote their figures, between markers that
name the command: ``<!-- begin: COMMAND -->``, or ``<!-- begin: COMMAND: PART -->`` for a
sentence. Here each such sentence is made again from the JSON the run recorded
(``docs/results/*.json``, ``benchmarks/bench.json``) and must be the text between its markers;
and the documents no command writes (the README, the changelog, the API and development pages,
the import guide, the examples, the tests' own text) may quote a closed-loop figure (a tracking
error in % of the lift, a landing speed) only if a recorded run has it.
"""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from camless_fmu.analysis.docgen import between_markers
from camless_fmu.analysis.quotes import QUOTES

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
DOCUMENTS = ([ROOT / "README.md", ROOT / "CHANGELOG.md"] + sorted((ROOT / "docs").glob("*.md"))
             + sorted((ROOT / "docs" / "decisions").glob("*.md")))
#: the headline runs (the events in every host, the controllers)
EVENTS = ("hosts.json", "controllers.json")
#: written by no command -> the recorded runs its closed-loop figures must come from
UNWRITTEN = {ROOT / "README.md": EVENTS, ROOT / "CHANGELOG.md": EVENTS, ROOT / "docs" / "api.md": EVENTS,
             ROOT / "docs" / "development.md": EVENTS, ROOT / "docs" / "import-guide.md": EVENTS,
             ROOT / "docs" / "reliability.md": EVENTS + ("faults.json",),
             **{f: EVENTS for f in sorted((ROOT / "examples").glob("*.py"))},
             **{f: EVENTS for f in sorted((ROOT / "tests").glob("test_*.py")) if f.name != "test_documents.py"}}


def _bench():
    spec = importlib.util.spec_from_file_location("bench", ROOT / "benchmarks" / "bench.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _quoted() -> dict:
    """marker command -> the text a recorded run gives it."""
    out = {}
    for name, (file, make) in QUOTES.items():
        for part, text in make(json.loads((RESULTS / file).read_text())).items():
            out[f"camless-fmu report {name}: {part}"] = text
    rows = json.loads((ROOT / "benchmarks" / "bench.json").read_text())
    for part, text in _bench().quotes(rows).items():
        out[f"python benchmarks/bench.py --docs: {part}"] = text
    return out


@pytest.mark.parametrize("command", sorted(_quoted()))
def test_a_sentence_quoting_a_run_is_made_from_its_record(command):
    text = _quoted()[command]
    found = []
    for doc in DOCUMENTS:
        body = doc.read_text()
        again = between_markers(body, command, text)
        if again is not None:
            found.append(doc.name)
            assert again == body, (f"{doc.relative_to(ROOT)}: the text between <!-- begin: {command} --> and its end "
                                   f"is not the recorded run's; run the command (or its report) again")
    assert found, f"no document carries <!-- begin: {command} -->"


def _recorded_figures(files) -> tuple[set, set]:
    """The tracking errors (% of the lift, two decimals) and landing speeds (m/s, three
    decimals) of the recorded runs ``files`` (in ``docs/results``)."""
    errors, landings = set(), set()

    def walk(x, key=""):
        if isinstance(x, dict):
            for k, v in x.items():
                walk(v, k)
        elif isinstance(x, list):
            for v in x:
                walk(v, key)
        elif isinstance(x, float):
            if key.endswith("_rel"):
                errors.add(f"{100 * x:.2f}")
            if "seating" in key or "landing" in key:
                landings.add(f"{x:.3f}")

    for f in files:
        walk(json.loads((RESULTS / f).read_text()))
    return errors, landings


GENERATED = re.compile(r"<!-- begin: (.*?) -->.*?<!-- end: \1 -->", re.S)
#: a quoted figure: a percentage with two decimals, a speed in m/s with three (a bound is
#: written with fewer: "within 0.5 %", "below 0.1 m/s")
FIGURE = re.compile(r"(?<![\d.])(\d+\.\d{2}) %|(?<![\d.])(\d\.\d{3}) m/s")


@pytest.mark.parametrize("doc", sorted(UNWRITTEN), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_document_quotes_a_closed_loop_figure_no_run_recorded(doc):
    """Outside the generated text, a tracking error or a landing speed quoted in the document
    is one of its recorded runs' (the figures of the last release's import guide, 0.41 / 0.67 /
    0.73 %, would fail here)."""
    errors, landings = _recorded_figures(UNWRITTEN[doc])
    text = GENERATED.sub("", doc.read_text())
    stray = []
    for m in FIGURE.finditer(text):
        value, recorded = (m.group(1), errors) if m.group(1) else (m.group(2), landings)
        if value not in recorded:
            stray.append(f"line {text[:m.start()].count(chr(10)) + 1}: {m.group(0)}")
    assert not stray, f"{doc.relative_to(ROOT)} quotes figures no recorded run has ({', '.join(UNWRITTEN[doc])}): {stray}"


def test_the_check_finds_a_figure_no_run_recorded(tmp_path):
    """The last release's sentence of the import guide (with the stamp ports wired) against this
    release's recorded runs."""
    errors, _ = _recorded_figures(EVENTS)
    old = "Gauss-Seidel controller first 0.23 %, lift profile first 0.26 %, Jacobi 0.49 %"
    assert [m.group(1) for m in FIGURE.finditer(old) if m.group(1) not in errors] == ["0.23", "0.26", "0.49"]


def test_a_report_writes_the_sentences_that_quote_it(tmp_path):
    """``camless-fmu report hosts`` rewrites every sentence between its quote markers from the
    JSON it has just recorded (here the recorded one, copied)."""
    from camless_fmu.analysis.quotes import splice_quotes

    out = tmp_path / "results"
    out.mkdir()
    (out / "hosts.json").write_text((RESULTS / "hosts.json").read_text())
    doc = tmp_path / "guide.md"
    doc.write_text("Measured:\n\n<!-- begin: camless-fmu report hosts: schedules -->\n8000 rpm: 0.41 %\n"
                   "<!-- end: camless-fmu report hosts: schedules -->\n\nmore\n")
    assert splice_quotes("hosts", out, [doc, tmp_path / "missing.md"]) == [str(doc)]
    text = doc.read_text()
    assert "0.41 %" not in text and _quoted()["camless-fmu report hosts: schedules"] in text
    assert text.startswith("Measured:\n") and text.endswith("\nmore\n")
    assert splice_quotes("hosts", out, [doc]) == []                  # current: nothing written


def test_ci_runs_the_readmes_test_command_in_a_virtual_environment_inside_the_checkout():
    readme, ci = (ROOT / "README.md").read_text(), (ROOT / ".ci" / "run").read_text()
    command = 'python3 -m pip install -e ".[test]" && python3 -m pytest\n'
    assert command in readme
    assert 'python3 -m pip install --quiet -e ".[test]"\n' in ci and "\npython3 -m pytest\n" in ci
    assert "python3 -m venv .venv" in ci and ". .venv/bin/activate" in ci
