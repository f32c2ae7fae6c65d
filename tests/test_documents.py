"""The figures in the documents are those of the recorded runs.

The reports (``camless-fmu report NAME``) and the benchmark (``python benchmarks/bench.py
--docs``) write their tables, and the sentences that quote their figures, between markers that
name the command: ``<!-- begin: COMMAND -->``, or ``<!-- begin: COMMAND: PART -->`` for a
sentence. Here each such sentence is made again from the JSON the run recorded
(``docs/results/*.json``, ``benchmarks/bench.json``) and must be the text between its markers.

Outside the markers:

* the documents a newcomer reads first (the README, the model, the results, the import guide and
  the decision records: :data:`STRICT`) quote no closed-loop figure at all: each one they give is
  in a sentence a recorded run makes;
* every other document (the changelog, the other pages, the examples, the tests' own text) may
  quote a closed-loop figure only if one of its recorded runs (:data:`RECORDS`) has it.

A closed-loop figure is a tracking error in % of the lift with two or three decimals, or a
landing speed in m/s with three (a bound is written with fewer: "within 0.5 %", "below 0.1 m/s");
a range or a list of them (``0.24-0.65 %``, ``0.096 / 0.095 %``) is each of its figures.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import re
from pathlib import Path

import pytest

from camless_fmu.analysis.docgen import between_markers
from camless_fmu.analysis.quotes import QUOTES

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
DECISIONS = sorted((ROOT / "docs" / "decisions").glob("*.md"))
DOCUMENTS = [ROOT / "README.md", ROOT / "CHANGELOG.md"] + sorted((ROOT / "docs").glob("*.md")) + DECISIONS
#: read first: no closed-loop figure outside the recorded runs' sentences
STRICT = [ROOT / "README.md", ROOT / "docs" / "model.md", ROOT / "docs" / "results.md",
          ROOT / "docs" / "import-guide.md"] + DECISIONS
#: the headline runs (the events in every host, the controllers)
EVENTS = ("hosts.json", "controllers.json")
#: the records other documents quote beside the headline runs
EXTRA = {ROOT / "docs" / "reliability.md": ("faults.json",), ROOT / "docs" / "performance.md": ("montecarlo-10000.json",),
         ROOT / "tests" / "test_learning.py": ("learning.json",)}
#: every other document -> the recorded runs its closed-loop figures must come from
RECORDS = {f: EVENTS + EXTRA.get(f, ()) for f in DOCUMENTS + sorted((ROOT / "examples").glob("*.py"))
           + sorted((ROOT / "tests").glob("test_*.py")) if f not in STRICT and f.name != "test_documents.py"}


def _bench():
    spec = importlib.util.spec_from_file_location("bench", ROOT / "benchmarks" / "bench.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _record(file: str) -> dict:
    return json.loads((RESULTS / file).read_text())


def quoted(records: dict | None = None) -> dict:
    """marker command -> the text a recorded run gives it (``records``: file -> its JSON, the
    recorded files by default)."""
    out = {}
    for name, (file, make) in QUOTES.items():
        data = records[file] if records and file in records else _record(file)
        for part, text in make(data).items():
            out[f"camless-fmu report {name}: {part}"] = text
    rows = json.loads((ROOT / "benchmarks" / "bench.json").read_text())
    for part, text in _bench().quotes(rows).items():
        out[f"python benchmarks/bench.py --docs: {part}"] = text
    return out


def stale_sentences(texts: dict, documents) -> list:
    """(document, command) of every quoted sentence in ``documents`` that is not the text
    ``texts`` gives it."""
    stale = []
    for command, text in texts.items():
        for doc in documents:
            body = doc.read_text()
            again = between_markers(body, command, text)
            if again is not None and again != body:
                stale.append((doc.relative_to(ROOT).as_posix(), command))
    return stale


@pytest.mark.parametrize("command", sorted(quoted()))
def test_a_sentence_quoting_a_run_is_made_from_its_record(command):
    text = quoted()[command]
    found = [doc for doc in DOCUMENTS if between_markers(doc.read_text(), command, text) is not None]
    assert found, f"no document carries <!-- begin: {command} -->"
    assert not stale_sentences({command: text}, found), (
        f"the text between <!-- begin: {command} --> and its end is not the recorded run's; run the command "
        f"(or its report) again")


#: keys of errors as fractions of the lift; keys whose error is a percentage already, or either
#: (the Monte-Carlo statistics of the robustness report are percentages, the ablation's fractions);
#: keys of errors in metres, which a percentage of the lift is not
FRACTION = re.compile(r"^(error|p50|p95|max)$|_rel$|^error_(from|last|range|\d)")
EITHER = {"error_p50", "error_p95", "error_max", "error_p95_unsaturated"}
LANDING = re.compile(r"seating|landing")


def test_every_quote_marker_names_a_sentence_of_a_recorded_run():
    """A document's ``<!-- begin: COMMAND: PART -->`` names a sentence some record makes (a marker
    no run fills would keep whatever text was last put there)."""
    texts = quoted()
    orphans = []
    for doc in DOCUMENTS:
        for command in re.findall(r"(?m)^\s*<!-- begin: ((?:camless-fmu report|python benchmarks/bench.py --docs)"
                                  r"[^>]*?: [^>]+?) -->", doc.read_text()):
            if command not in texts:
                orphans.append(f"{doc.relative_to(ROOT)}: {command}")
    assert not orphans, orphans


def recorded_figures(records) -> tuple[set, set]:
    """The tracking errors (% of the lift, with two and with three decimals) and the landing speeds
    (m/s, three decimals) of the recorded runs ``records`` (their JSON), by the key that holds each
    number (:data:`FRACTION`, :data:`EITHER`, :data:`LANDING`; a list's numbers by the list's)."""
    errors, landings = set(), set()

    def walk(x, key):
        if isinstance(x, dict):
            for k, v in x.items():
                walk(v, str(k))
        elif isinstance(x, list):
            for v in x:
                walk(v, key)
        elif isinstance(x, float):
            values = (100 * x, x) if key in EITHER else (100 * x,) if FRACTION.search(key) else ()
            for v in values:
                errors.update((f"{v:.2f}", f"{v:.3f}"))
            if LANDING.search(key):
                landings.add(f"{x:.3f}")

    for data in records:
        walk(data, "")
    return errors, landings


GENERATED = re.compile(r"<!-- begin: (.*?) -->.*?<!-- end: \1 -->", re.S)
_NUMBER = r"\d+\.\d{2,3}"
_JOIN = r"\s*(?:-|/|and|or|to|against)\s*"
#: a quoted figure, or a range or list of them: a percentage with two or three decimals, a speed
#: in m/s with three (a bound is written with fewer: "within 0.5 %", "below 0.1 m/s")
FIGURE = re.compile(rf"(?<![\d.])((?:{_NUMBER}{_JOIN})*{_NUMBER}) %|(?<![\d.])((?:\d\.\d{{3}}{_JOIN})*\d\.\d{{3}}) m/s")


def figures(text: str) -> list:
    """(line, kind, figure) of every closed-loop figure in ``text`` outside the generated text;
    kind ``%`` or ``m/s``."""
    text = GENERATED.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    out = []
    for m in FIGURE.finditer(text):
        line = text[:m.start()].count("\n") + 1
        group, kind = (m.group(1), "%") if m.group(1) else (m.group(2), "m/s")
        out += [(line, kind, v) for v in re.findall(r"\d+\.\d+", group)]
    return out


def stray_figures(text: str, records) -> list:
    """The figures of ``text`` (outside its generated text) that none of ``records`` has."""
    errors, landings = recorded_figures(records)
    return [f"line {line}: {v} {kind}" for line, kind, v in figures(text)
            if v not in (errors if kind == "%" else landings)]


@pytest.mark.parametrize("doc", STRICT, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_documents_read_first_quote_no_figure_outside_the_recorded_sentences(doc):
    """model.md, results.md, the README, the import guide and the decision records: a figure in
    their prose would be typed by hand; each is in a sentence made from a recorded run instead."""
    found = figures(doc.read_text())
    assert not found, (f"{doc.relative_to(ROOT)} quotes figures outside the sentences of recorded runs: "
                       f"{[f'line {line}: {v} {kind}' for line, kind, v in found]}")


@pytest.mark.parametrize("doc", sorted(RECORDS), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_document_quotes_a_closed_loop_figure_no_run_recorded(doc):
    """Outside the generated text, a tracking error or a landing speed quoted in the document
    is one of its recorded runs' (the figures of the last release's import guide, 0.41 / 0.67 /
    0.73 %, would fail here)."""
    stray = stray_figures(doc.read_text(), [_record(f) for f in RECORDS[doc]])
    assert not stray, f"{doc.relative_to(ROOT)} quotes figures no recorded run has ({', '.join(RECORDS[doc])}): {stray}"


def test_the_documents_read_first_are_covered():
    """Every document a newcomer reads first is checked, and each carries sentences of the
    recorded runs (the model, the results and the decision records quote the reports)."""
    names = {p.relative_to(ROOT).as_posix() for p in STRICT}
    assert {"README.md", "docs/model.md", "docs/results.md", "docs/import-guide.md"} <= names
    assert DECISIONS and all(d.name[:4].isdigit() and d.name[4] == "-" for d in DECISIONS)
    texts = quoted()
    for doc in STRICT:
        body = doc.read_text()
        assert any(between_markers(body, c, t) is not None for c, t in texts.items()), doc.name


# -- the test of the test ------------------------------------------------------------------------------
def _changed(data, old: float, new: float):
    """``data`` with every float equal to ``old`` replaced by ``new`` (a recorded figure changed,
    in every place the record holds it)."""
    if isinstance(data, dict):
        return {k: _changed(v, old, new) for k, v in data.items()}
    if isinstance(data, list):
        return [_changed(v, old, new) for v in data]
    return new if isinstance(data, float) and data == old else data


def _floats(data):
    if isinstance(data, dict):
        for v in data.values():
            yield from _floats(v)
    elif isinstance(data, list):
        for v in data:
            yield from _floats(v)
    elif isinstance(data, float):
        yield data


def test_a_changed_recorded_figure_fails_the_check():
    """The default controller's error at 8000 rpm, as ``camless-fmu report controllers`` recorded
    it, moved by a tenth of a percent of the lift: every document that quotes it (the README's
    sentence, the model's and the results') is then stale, and a page that quoted it by hand would
    quote a figure no run has."""
    data = _record("controllers.json")
    run = data["runs"]["8000 default controller, BE, the defaults"]
    old = run["max_position_error_rel"]
    moved = _changed(copy.deepcopy(data), old, old + 0.001)
    stale = stale_sentences(quoted({"controllers.json": moved}), DOCUMENTS)
    assert ("README.md", "camless-fmu report controllers: events") in stale
    assert ("docs/results.md", "camless-fmu report controllers: events") in stale
    assert not stale_sentences(quoted(), DOCUMENTS)                 # the recorded figure: all current
    figure = f"{100 * old:.2f}"
    sentence = f"The cascade tracks within {figure} % of the lift.\n"
    assert stray_figures(sentence, [data]) == []
    # the record without that figure anywhere (the same error in flight rounds to it too)
    gone = data
    for x in sorted({x for x in _floats(data) if f"{100 * x:.2f}" == figure}):
        gone = _changed(gone, x, x + 0.01)
    assert stray_figures(sentence, [gone]) == [f"line 1: {figure} %"]


def test_the_check_finds_a_figure_no_run_recorded():
    """The last release's sentence of the import guide (with the stamp ports wired) against this
    release's recorded runs; a range and a list count figure by figure; the generated text is not
    read."""
    records = [_record(f) for f in EVENTS]
    old = "Gauss-Seidel controller first 0.23 %, lift profile first 0.26 %, Jacobi 0.49 %"
    assert [v for _, _, v in figures(old)] == ["0.23", "0.26", "0.49"]
    assert len(stray_figures(old, records)) == 3
    assert [v for _, _, v in figures("within 0.24-0.65 % and 0.022 / 0.061 m/s")] == ["0.24", "0.65", "0.022", "0.061"]
    assert figures("within 0.5 %, below 0.1 m/s, 1.2 %") == []
    assert figures("<!-- begin: x -->\n0.23 %\n<!-- end: x -->\n0.24 %") == [(4, "%", "0.24")]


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
    assert "0.41 %" not in text and quoted()["camless-fmu report hosts: schedules"] in text
    assert text.startswith("Measured:\n") and text.endswith("\nmore\n")
    assert splice_quotes("hosts", out, [doc]) == []                  # current: nothing written


def test_no_document_or_source_cites_a_path_outside_the_repository():
    """A path a reader cannot open in the checkout is a figure nobody can rerun: no document,
    source, script or test names a file of another tree (an absolute path, a tool the repository
    does not have)."""
    files = DOCUMENTS + sorted(ROOT.glob("src/**/*.py")) + sorted(ROOT.glob("tests/*.py")) + \
        sorted(ROOT.glob("tools/*")) + sorted(ROOT.glob("benchmarks/*.py")) + sorted(ROOT.glob("examples/*.py"))
    bad = []
    for f in files:
        if f == Path(__file__):
            continue
        text = f.read_text(errors="replace")
        for m in re.finditer(r"(?<![\w./-])(?:tools|benchmarks|examples|scripts)/[\w./-]+\.(?:py|sh)\b", text):
            if not (ROOT / m.group(0)).exists():
                bad.append(f"{f.relative_to(ROOT)}: {m.group(0)}")
        for m in re.finditer(r"/work/[\w./-]+|/home/\w+/[\w./-]+", text):
            bad.append(f"{f.relative_to(ROOT)}: {m.group(0)}")
    assert not bad, bad


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_every_link_of_the_documents_resolves():
    """A relative link of a document (a figure, another page, a decision record) names a file of
    the checkout."""
    bad = []
    for doc in DOCUMENTS:
        for m in LINK.finditer(doc.read_text()):
            target = m.group(1)
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (doc.parent / target).exists():
                bad.append(f"{doc.relative_to(ROOT)}: {target}")
    assert not bad, bad


def test_the_results_folder_keeps_what_a_reader_reads():
    """docs/results holds tables, plots and small summaries, at most 2 MB; the raw points the
    reports write (``raw/``) are not committed."""
    import subprocess

    listed = subprocess.run(["git", "ls-files", "-z", "docs/results"], capture_output=True, text=True, cwd=ROOT)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    files = [ROOT / f for f in listed.stdout.split("\0") if f]
    assert files and not [f for f in files if "/raw/" in f.as_posix() or f.name == "points.jsonl"]
    assert sum(f.stat().st_size for f in files if f.exists()) <= 2 * 1024 * 1024
    ignored = subprocess.run(["git", "check-ignore", "-q", "docs/results/raw/points.jsonl"], cwd=ROOT)
    assert ignored.returncode == 0


def test_ci_runs_the_readmes_test_command_in_a_virtual_environment_inside_the_checkout():
    readme, ci = (ROOT / "README.md").read_text(), (ROOT / ".ci" / "run").read_text()
    command = 'python3 -m pip install -e ".[test]" && python3 -m pytest\n'
    assert command in readme
    assert 'python3 -m pip install --quiet -e ".[test]"\n' in ci and "\npython3 -m pytest\n" in ci
    assert "python3 -m venv .venv" in ci and ". .venv/bin/activate" in ci
