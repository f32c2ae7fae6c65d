"""The rules of a connection, written once for the system files and the master.

A connection runs from an existing output of one component to an existing input of another, and
an input is fed by one connection at most. Equal units connect. A port without a unit (pythonfmu 0.7 cannot declare units, so a
third-party pythonfmu FMU has none) connects to anything, with a warning that names both ends;
two different declared units (m to V) are an error.
"""

from __future__ import annotations

import logging

__all__ = ["check_units", "check_connections", "variable_unit"]

log = logging.getLogger("camless_fmu.cosim.units")


def variable_unit(v) -> str:
    """The unit of an fmpy model variable: its own, else its declared type's, else ''."""
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""


def check_units(unit_out: str, unit_in: str, label: str, error=ValueError) -> None:
    """Raise ``error`` for a real conflict; warn when one end declares no unit."""
    if unit_out == unit_in:
        return
    if not unit_out or not unit_in:
        log.warning("%s: output in %s, input in %s; connected without a unit check", label,
                    unit_out or "no unit", unit_in or "no unit")
        return
    raise error(f"{label}: unit mismatch, output in {unit_out} and input in {unit_in}")


def check_connections(connections, outputs: dict, inputs: dict, error=ValueError) -> dict:
    """Check ``(src, out, dst, inp)`` connections against the components' ``outputs`` and
    ``inputs`` (component -> {port: unit}); returns ``{(dst, inp): (src, out)}``."""
    fed = {}
    for src, out, dst, inp in connections:
        label = f"connection {src}.{out} -> {dst}.{inp}"
        for n in (src, dst):
            if n not in outputs:
                raise error(f"{label}: no component {n!r} in the system")
        if out not in outputs[src]:
            raise error(f"{label}: {src} has no output {out!r} (outputs: {', '.join(outputs[src])})")
        if inp not in inputs[dst]:
            raise error(f"{label}: {dst} has no input {inp!r} (inputs: {', '.join(inputs[dst])})")
        check_units(outputs[src][out], inputs[dst][inp], label, error)
        if (dst, inp) in fed:
            s0, o0 = fed[(dst, inp)]
            raise error(f"input {dst}.{inp} is fed twice: by {s0}.{o0} and by {src}.{out}")
        fed[(dst, inp)] = (src, out)
    return fed
