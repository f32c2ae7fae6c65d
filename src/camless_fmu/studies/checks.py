"""The checks at the boundary: every value a user gives, before any FMU runs.

A value reaches a run from the command line (``--set lift.rpm=7000``, ``--step``, ``--cycles``),
a scenario file, the Python API or a sweep's grid. Each is checked against the declaration of
what it sets:

* a parameter of an FMU against its declaration in that FMU's model description (type, unit,
  ``min``, ``max``; for this project's own FMUs also whether the lower end is open, from the
  parameter record's ``P(...)`` metadata, which FMI 2.0 cannot say), whatever the FMU is;
* a run setting (step, cycles, stop time) against :data:`camless_fmu.studies.scenario.SETTINGS`.

Each refusal is an :class:`InputError` of one line that names the parameter, the value, the unit
and the range, e.g. ``lift.rpm = -5 1/min is outside its range [1, 20000] 1/min``.
"""

from __future__ import annotations

import difflib
import math
import numbers
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["InputError", "Declaration", "declaration_of_field", "declarations", "check_value",
           "split_key", "check_parameters", "check_stop_time", "shown"]


class InputError(ValueError):
    """A value refused at the boundary; the message is one line naming the parameter, the value,
    its unit and the range."""


@dataclass(frozen=True)
class Declaration:
    """What a value may be: its type (``Real``, ``Integer``, ``Boolean``, ``String`` or
    ``Enumeration``), unit and range ``[min, max]`` (``(min, max]`` with ``lo_open``)."""

    name: str
    type: str = "Real"
    unit: str = ""
    min: float | None = None
    max: float | None = None
    lo_open: bool = False
    start: object = None
    description: str = ""

    def range_text(self) -> str:
        """The range as the messages give it: ``[1, 20000] 1/min``, ``false or true (no unit)``."""
        unit = self.unit or "no unit"
        if self.type == "Boolean":
            return f"false or true ({unit})"
        if self.type == "String":
            return f"any text ({unit})"
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        interval = f"{'(' if self.lo_open or self.min is None else '['}{lo}, {hi}{')' if self.max is None else ']'}"
        return f"{interval} {self.unit}" if self.unit else f"{interval} (no unit)"



def declaration_of_field(f, name: str | None = None) -> Declaration:
    """The declaration of a parameter record's field (its ``P(...)`` metadata)."""
    m = f.metadata
    kind = {"real": "Real", "int": "Integer", "bool": "Boolean"}[m.get("kind", "real")]
    return Declaration(name or f.name, kind, m["unit"], None if kind == "Boolean" else m["min"],
                       None if kind == "Boolean" else m["max"], bool(m.get("lo_open")), f.default,
                       m["description"])


def _open_lower_ends(md) -> dict:
    """``{parameter: lo_open}`` of one of this project's FMUs (from the parameter records of its
    spec); empty for any other FMU."""
    if not (md.generationTool or "").startswith("camless-fmu"):
        return {}
    from camless_fmu.fmi.registry import SPECS

    spec = SPECS.get(md.modelName)
    if spec is None:
        return {}
    return {prefix + f.name: bool(f.metadata.get("lo_open")) for prefix, rec in spec.params for f in fields(rec)}


def _number(x):
    return None if x in (None, "") else float(x)


def declarations(component: str, ports: dict) -> dict:
    """``{parameter: Declaration}`` of a component from its FMU's model description (``ports``
    of :func:`camless_fmu.cosim.system.fmu_ports`); the declarations are named
    ``component.parameter``."""
    from camless_fmu.cosim.units import variable_unit

    md = ports["md"]
    open_ends = _open_lower_ends(md)
    out = {}
    for v in md.modelVariables:
        if v.causality != "parameter":
            continue
        dt = v.declaredType
        lo = v.min if v.min is not None else getattr(dt, "min", None)
        hi = v.max if v.max is not None else getattr(dt, "max", None)
        if v.type == "Enumeration" and dt is not None and lo is None and getattr(dt, "items", None):
            values = [int(i.value) for i in dt.items]
            lo, hi = min(values), max(values)
        out[v.name] = Declaration(f"{component}.{v.name}", v.type, variable_unit(v),
                                  None if v.type in ("Boolean", "String") else _number(lo),
                                  None if v.type in ("Boolean", "String") else _number(hi),
                                  open_ends.get(v.name, False), v.start, v.description or "")
    return out


def _is_bool(value) -> bool:
    return isinstance(value, (bool, np.bool_))


def shown(value) -> str:
    """A value as the messages write it: ``-5``, ``1e+09``, ``true``, ``'fast'``."""
    if _is_bool(value):
        return "true" if value else "false"
    if isinstance(value, str):
        try:
            float(value)
            return value.strip()            # a number as the user typed it
        except ValueError:
            return repr(value)
    if isinstance(value, numbers.Real) and not isinstance(value, numbers.Integral):
        return f"{float(value):.12g}"
    return str(value)


def _refuse(d: Declaration, value, problem: str):
    raise InputError(f"{d.name} = {shown(value)} {problem}; its range is {d.range_text()}")


def check_value(d: Declaration, value):
    """``value`` as the FMU takes it (``float``, ``int``, ``bool`` or ``str``), from a number (a
    numpy scalar too), a Boolean or the text a user typed; :class:`InputError` for anything
    outside ``d``."""
    if d.type == "String":
        if not isinstance(value, str):
            _refuse(d, value, "is not text")
        return value
    if d.type == "Boolean":
        if _is_bool(value):
            return bool(value)
        if isinstance(value, numbers.Integral) and value in (0, 1):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in ("true", "false", "1", "0"):
            return value.strip().lower() in ("true", "1")
        _refuse(d, value, "is not a Boolean")
    x = _as_number(d, value)
    if d.type in ("Integer", "Enumeration"):
        if not x.is_integer():
            _refuse(d, value, "is not an integer")
        x = int(x)
    low = d.min is not None and (x <= d.min if d.lo_open else x < d.min)
    if low or (d.max is not None and x > d.max):
        text = f"{shown(value)} {d.unit}" if d.unit else shown(value)
        raise InputError(f"{d.name} = {text} is outside its range {d.range_text()}")
    return x


def _as_number(d: Declaration, value) -> float:
    if _is_bool(value):
        _refuse(d, value, "is not a number")
    if isinstance(value, str):
        try:
            x = float(value.strip())
        except ValueError:
            _refuse(d, value, "is not a number")
    elif isinstance(value, numbers.Real):
        x = float(value)
    else:
        _refuse(d, value, "is not a number")
    if not math.isfinite(x):
        _refuse(d, value, "is not finite")
    return x


def split_key(key: str, components=()) -> tuple[str, str]:
    """``'lift.rpm'`` -> ``('lift', 'rpm')`` (the parameter may hold dots: ``model.K_q``);
    :class:`InputError` for a key without a component."""
    comp, dot, name = str(key).partition(".")
    if not dot or not comp or not name:
        known = f" (components: {', '.join(components)})" if components else ""
        raise InputError(f"{key!r} is not COMPONENT.PARAMETER{known}")
    return comp, name


def _unknown(comp: str, name: str, known: dict) -> InputError:
    near = difflib.get_close_matches(name, list(known), n=1)
    hint = f"; did you mean {near[0]!r}?" if near else ""
    return InputError(f"{comp}.{name}: component {comp} has no parameter {name!r}{hint} "
                      f"(its parameters: {', '.join(known)})")


def check_parameters(values: dict, ports: dict) -> dict:
    """``{'component.parameter': value}`` checked against the declarations of the components'
    FMUs (``ports``: component -> :func:`~camless_fmu.cosim.system.fmu_ports`); returns the
    values as the FMUs take them. :class:`InputError` (one line) for an unknown component or
    parameter, or a value outside its declaration."""
    out, known_by = {}, {}
    for key, value in values.items():
        comp, name = split_key(key, list(ports))
        if comp not in ports:
            raise InputError(f"{key}: the system has no component {comp!r} (components: {', '.join(ports)})")
        known = known_by.setdefault(comp, declarations(comp, ports[comp]))
        if name not in known:
            raise _unknown(comp, name, known)
        out[key] = check_value(known[name], value)
    return out


def check_stop_time(stop_time: float, step: float, origin: str = "") -> int:
    """The number of steps of a run of ``stop_time`` [s] at ``step`` [s]; :class:`InputError`
    when it is not a whole number of steps of at least one (``origin``: where the stop time
    came from, for the message)."""
    n = round(stop_time / step)
    head = f"stop_time = {stop_time:.12g} s" + (f" ({origin})" if origin else "")
    if n < 1:
        raise InputError(f"{head} is shorter than one step of {step:g} s")
    if abs(n * step - stop_time) > 1e-6 * step:
        raise InputError(f"{head} is not a whole number of {step:g} s steps")
    return n
