"""The sentences of the documents that quote a report's figures, made from the JSON it records.

A report's tables go between ``<!-- begin: camless-fmu report NAME -->`` and its end marker
(:func:`camless_fmu.analysis.reports.splice`); a sentence of the README or the import guide that
quotes its figures goes between ``<!-- begin: camless-fmu report NAME: PART -->`` and the
matching end marker. :data:`QUOTES` says, per report, the JSON it records in ``docs/results/``
and the function that makes its sentences from it; :func:`splice_quotes` writes them (each
report run does), and ``tests/test_documents.py`` checks that the documents hold the sentences
of the recorded runs.
"""

from __future__ import annotations

import json
from pathlib import Path

from camless_fmu.analysis.docgen import between_markers

__all__ = ["QUOTES", "controllers_quotes", "host_quotes", "splice_quotes"]

#: the hosts a sentence quotes, by the short name it gives them (labels of ``hosts.json``)
_HOSTS = [("Gauss-Seidel controller first", "this master, Gauss-Seidel, controller first"),
          ("lift profile first", "this master, Gauss-Seidel, lift profile first (a generic host's order)"),
          ("Jacobi", "this master, Jacobi"), ("OSP libcosim", "OSP libcosim (fixed step, Jacobi)"),
          ("Renault's FMU Container", "Renault's FMU Container, parallel mode (a compiled C host)")]


def _error(m: dict) -> str:
    return f"{100 * m['max_position_error_rel']:.2f} %"


def _landing(m: dict) -> str:
    return f"{m['seating_velocity']:.3f}" if m.get("landed") else "not landed"


def host_quotes(data: dict) -> dict:
    """The events at 8000 and 7000 rpm in every host (``camless-fmu report hosts``)."""
    parts = []
    for rpm in ("8000.0", "7000.0"):
        rows = [(short, data[label][rpm]) for short, label in _HOSTS]
        errors = ", ".join(f"{short} {_error(m)}" for short, m in rows)
        parts.append(f"{float(rpm):.0f} rpm: {errors} of the lift, landing at "
                     f"{', '.join(_landing(m) for _, m in rows)} m/s")
    return {"schedules": "; ".join(parts) + " (`camless-fmu report hosts`)."}


def controllers_quotes(data: dict) -> dict:
    """The cascade's events at 8000 and 7000 rpm (``camless-fmu report controllers``)."""
    a, b = (data[f"{rpm} default controller, BE, default eta"] for rpm in (8000, 7000))
    return {"events": f"The cascade at 8000 and 7000 rpm: {_error(a)} and {_error(b)} of the lift, landing at "
                      f"{_landing(a)} and {_landing(b)} m/s (`camless-fmu report controllers`)."}


#: report -> (the JSON it records, its sentences: ``make(data) -> {part: text}``)
def _margins_quotes(data: dict) -> dict:
    from camless_fmu.analysis.margins_report import margins_quotes
    return margins_quotes(data)


QUOTES = {"controllers": ("controllers.json", controllers_quotes), "hosts": ("hosts.json", host_quotes),
          "margins": ("margins.json", _margins_quotes)}


def splice_quotes(name: str, out, docs) -> list:
    """Put the sentences quoting report ``name``, made from the JSON it recorded in ``out``,
    between their markers in ``docs``; returns the documents written."""
    if name not in QUOTES:
        return []
    file, make = QUOTES[name]
    texts = make(json.loads((Path(out) / file).read_text()))
    written = []
    for doc in map(Path, docs):
        if not doc.exists():
            continue
        body = original = doc.read_text()
        for part, text in texts.items():
            body = between_markers(body, f"camless-fmu report {name}: {part}", text) or body
        if body != original:
            doc.write_text(body)
            written.append(str(doc))
    return written
