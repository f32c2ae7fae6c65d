"""The parameter field ``P``, the range check of every record, and the record helpers."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field, fields

__all__ = ["ParameterError", "P", "P_default", "describe", "with_overrides"]


class ParameterError(ValueError):
    """A parameter value outside its valid range (the message names field, value and range)."""


# P and P_default run while the records' classes are defined, at import, before the mutation run
# (tools/mutation.sh) can switch a mutant on: no test can kill a mutant of theirs, so the run leaves
# them out; what they build is tested (tests/test_cores_units.py, the records' metadata)
def P(default, unit: str, lo: float, hi: float, description: str, source: str = "estimate",  # pragma: no mutate block
      lo_open: bool = False, kind: str = "real"):
    """A parameter field with its unit, valid range ``[lo, hi]`` (or ``(lo, hi]``) and source."""
    return field(default=default, metadata=dict(unit=unit, min=lo, max=hi, lo_open=lo_open,
                                                description=description, source=source,
                                                kind=kind))


def P_default(record_type, name: str, default):  # pragma: no mutate block
    """The parameter ``name`` of ``record_type`` with another default, for a record that derives
    from it: the unit, range, description and source stay declared once, where ``record_type``
    declares them."""
    return field(default=default, metadata=record_type.__dataclass_fields__[name].metadata)


class _Checked:
    """Range check of every field at construction; a NaN or infinite value is always refused."""

    def __post_init__(self):
        for f in fields(self):
            m = f.metadata
            v = getattr(self, f.name)
            if m.get("kind") == "int":
                if isinstance(v, bool) or not isinstance(v, int):
                    if isinstance(v, float) and v.is_integer():
                        object.__setattr__(self, f.name, int(v))
                        v = int(v)
                    else:
                        raise ParameterError(
                            f"{type(self).__name__}.{f.name} = {v!r}: must be an integer")
            elif m.get("kind") == "bool":
                if v not in (0, 1, True, False):
                    raise ParameterError(f"{type(self).__name__}.{f.name} = {v!r}: must be a boolean")
                object.__setattr__(self, f.name, bool(v))
                continue
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"{type(self).__name__}.{f.name} = {v!r}: not a number") from None
            if not math.isfinite(x):
                raise ParameterError(f"{type(self).__name__}.{f.name} = {v!r}: must be finite")
            lo, hi = m["min"], m["max"]
            below = x <= lo if m.get("lo_open") else x < lo
            if below or x > hi:
                bracket = "(" if m.get("lo_open") else "["
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} = {v!r} {m['unit']}: outside the valid range "
                    f"{bracket}{lo:g}, {hi:g}]")
        self._check()

    def _check(self):
        """Cross-field checks of a record (overridden where needed)."""


def describe(record_type) -> list[dict]:
    """Rows (name, default, unit, min, max, description, source) for a parameter record type."""
    rows = []
    for f in fields(record_type):
        m = f.metadata
        rows.append(dict(name=f.name, default=f.default, unit=m["unit"], min=m["min"], max=m["max"],
                         description=m["description"], source=m["source"], kind=m.get("kind", "real")))
    return rows


def with_overrides(record, overrides: dict):
    """A copy of ``record`` with ``overrides`` applied; unknown names raise ``ParameterError``."""
    names = {f.name for f in fields(record)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ParameterError(f"{type(record).__name__}: unknown parameter(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(names))}")
    return dataclasses.replace(record, **overrides)
