"""The unit rule of a connection, written once for the system files and the master.

Equal units connect. A port without a unit (pythonfmu 0.7 cannot declare units, so a
third-party pythonfmu FMU has none) connects to anything, with a warning that names both ends;
two different declared units (m to V) are an error.
"""

from __future__ import annotations

import logging

__all__ = ["check_units", "variable_unit"]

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
