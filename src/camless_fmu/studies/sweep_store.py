"""The folder of a sweep: every point written as it finishes, the table at the end, resume.

``points.jsonl`` holds a header (what the sweep is: the points' hash, the run settings, the
FMUs' hash) and then one line per finished point (its index and its row), appended and flushed
as the point's task returns, in the order points finish. A sweep stopped at any moment (Ctrl-C,
a killed process, a lost machine) leaves every point it finished there; at most a line cut in
the middle, which is dropped. Resumed (``resume=True``), the store refuses a folder of another
sweep (other points, settings or FMUs), keeps the finished points and the sweep computes the
others only.

``sweep.csv`` (the table: the swept parameters, :data:`COLUMNS`, status and error; a failed point
is a row with its error) and ``sweep.json`` (the rows with their timings, the throughput) are
written from the rows in the order of the points, each value as it reads back from
``points.jsonl``: a resumed sweep's table is the uninterrupted one's, byte for byte. A sweep
that stops before its end writes them for the points it has, with a file ``INCOMPLETE``.
"""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path

from camless_fmu.studies.sweep_points import COLUMNS

__all__ = ["SweepStore", "TABLE_TAIL", "StoreMismatch"]

#: the table's columns after the swept parameters
TABLE_TAIL = COLUMNS + ["status", "error"]
FORMAT = 1


class StoreMismatch(ValueError):
    """A folder that holds another sweep than the one to resume."""


def _plain(x):
    """``x`` as it reads back from JSON (tuples as lists, floats exact)."""
    return json.loads(json.dumps(x, default=str))


class SweepStore:
    """The files of one sweep in ``out_dir`` (see the module)."""

    def __init__(self, out_dir, points: list, settings: dict, fmu_bundle: str):
        self.out = Path(out_dir)
        self.points = _plain(points)
        self.keys = list(dict.fromkeys(k for p in self.points for k in p))
        digest = hashlib.sha256(json.dumps(self.points, sort_keys=True).encode()).hexdigest()
        self.header = dict(format=FORMAT, points=len(self.points), points_sha256=digest,
                           settings=_plain(settings), fmu_bundle=fmu_bundle)
        self.path = self.out / "points.jsonl"
        self._file = None

    # -- points.jsonl ----------------------------------------------------------------------
    def open(self, resume: bool = False) -> dict:
        """Start the stream; returns ``{index: row}`` of the points already finished (with
        ``resume``, from the folder; otherwise none, and an older stream is replaced)."""
        self.out.mkdir(parents=True, exist_ok=True)
        done = self._read() if resume and self.path.exists() else {}
        with open(self.path, "w") as f:       # header and whole lines only: a cut line goes
            f.write(json.dumps(dict(sweep=self.header)) + "\n")
            for i in sorted(done):
                f.write(json.dumps(dict(i=i, row=done[i])) + "\n")
        self._file = open(self.path, "a")
        (self.out / "INCOMPLETE").write_text("the sweep has not finished: resume it with --resume\n")
        return done

    def _read(self) -> dict:
        lines = self.path.read_text().splitlines()
        try:
            header = json.loads(lines[0])["sweep"]
        except (IndexError, ValueError, KeyError, TypeError):
            raise StoreMismatch(f"{self.path} does not begin with a sweep's header") from None
        differ = [k for k in self.header if header.get(k) != self.header[k]]
        if differ:
            what = {"points": "the number of points", "points_sha256": "the points",
                    "settings": "the settings", "fmu_bundle": "the FMUs", "format": "the file format"}
            raise StoreMismatch(f"{self.out} holds another sweep ({', '.join(what.get(k, k) for k in differ)} "
                                f"differ): run it without --resume, or into another folder")
        done = {}
        for line in lines[1:]:
            try:
                rec = json.loads(line)
                i, row = int(rec["i"]), rec["row"]
            except (ValueError, KeyError, TypeError):
                continue                        # a line cut when the sweep was stopped
            if not 0 <= i < len(self.points) or any(row.get(k) != v for k, v in self.points[i].items()):
                raise StoreMismatch(f"{self.path}: the row of point {i} is not that point's")
            done.setdefault(i, row)
        return done

    def add(self, index: int, row: dict) -> dict:
        """Write a finished point now; returns its row as it reads back."""
        row = _plain(row)
        self._file.write(json.dumps(dict(i=index, row=row)) + "\n")
        self._file.flush()
        return row

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None

    # -- the table ---------------------------------------------------------------------------
    def finish(self, rows: list, meta: dict) -> bool:
        """Write ``sweep.csv`` and ``sweep.json`` of the rows there are (``None``: a point not
        finished); True (and no ``INCOMPLETE``) when every point is."""
        self.close()
        have = [r for r in rows if r is not None]
        with open(self.out / "sweep.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.keys + TABLE_TAIL, extrasaction="ignore")
            w.writeheader()
            w.writerows(have)
        complete = len(have) == len(rows)
        (self.out / "sweep.json").write_text(json.dumps(dict(meta, complete=complete, fmu_bundle=self.header["fmu_bundle"],
                                                             rows=rows), indent=2, default=str))
        marker = self.out / "INCOMPLETE"
        if complete:
            marker.unlink(missing_ok=True)
        else:
            marker.write_text(f"{len(have)} of {len(rows)} points finished: resume the sweep with --resume\n")
        return complete
