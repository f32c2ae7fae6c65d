"""Flat views of the parameter records for the step path.

A record is a frozen dataclass whose derived quantities (``a_n``, ``V_H``, ``c_m``, ...) are
properties, recomputed at every read. A core reads its parameters on every step, so it reads
them from a view: every field and every derived quantity of the record, taken once, as a plain
attribute. The values are the record's own (a property's expression evaluated once gives the
same float as at every later read), so a core computes the same bits through its view.

Compiled (``views.pxd``), a view is an extension type whose attributes are C ``double``,
``long`` and ``bint`` fields, which the compiled cores read without a dictionary lookup.
"""

from __future__ import annotations

from dataclasses import fields

from camless_fmu.physics.params.control import ControllerModel, ControllerParams, PIDParams
from camless_fmu.physics.params.plant import (HydraulicParams, LiftProfileParams, PiezoElectricalParams,
                                              ServoValveParams)

__all__ = ["view_names", "PiezoView", "ServoView", "HydraulicView", "LiftView", "ModelView", "StageView",
           "ControllerParamsView", "PIDParamsView"]


def view_names(record_type) -> tuple:
    """The names a view of ``record_type`` holds: its fields, then its properties."""
    props = sorted(k for k, v in vars(record_type).items() if isinstance(v, property))
    return tuple(f.name for f in fields(record_type)) + tuple(props)


def _common(names: tuple, other: tuple) -> tuple:  # pragma: no mutate block (runs at import, as params.P)
    """The names of ``names`` that ``other`` has too, in the order of ``names``."""
    return tuple(n for n in names if n in other)


class _View:
    """The values of a record's fields and properties, as attributes."""

    NAMES: tuple = ()

    def __init__(self, record):
        for name in self.NAMES:
            setattr(self, name, getattr(record, name))
        self.record = record

    def __repr__(self):
        return f"{type(self).__name__}({self.record!r})"


class PiezoView(_View):
    NAMES = view_names(PiezoElectricalParams)


class ServoView(_View):
    NAMES = view_names(ServoValveParams)


class HydraulicView(_View):
    NAMES = view_names(HydraulicParams)


class LiftView(_View):
    NAMES = view_names(LiftProfileParams)


class ModelView(_View):
    NAMES = view_names(ControllerModel)


class StageView(_View):
    """What the output stage and the sampling of both controllers read (their common fields)."""

    NAMES = _common(view_names(ControllerParams), view_names(PIDParams))


class ControllerParamsView(StageView):
    NAMES = view_names(ControllerParams)


class PIDParamsView(StageView):
    NAMES = view_names(PIDParams)
