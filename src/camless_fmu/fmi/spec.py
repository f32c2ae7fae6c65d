"""What defines an FMU, once: its parameter records, its ports and the adapter onto its core.

A :class:`FmuSpec` is FMI-free data: the slave (:mod:`camless_fmu.fmi.slave`) turns it into a
pythonfmu slave, the model description writer (:mod:`camless_fmu.fmi.model_description`) into
``modelDescription.xml``, and the documentation generator into the tables of ``docs/fmus.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Callable, Sequence

__all__ = ["Port", "FmuSpec", "UNIT_EXPONENTS", "UNIT_FACTOR", "plant_step", "plant_initialize"]


#: SI base-unit exponents (kg, m, s, A) of every unit used, for ``UnitDefinitions``.
UNIT_EXPONENTS = {
    "m": dict(m=1), "s": dict(s=1), "kg": dict(kg=1), "A": dict(A=1),
    "m/s": dict(m=1, s=-1), "m/s2": dict(m=1, s=-2), "m/s3": dict(m=1, s=-3),
    "N": dict(kg=1, m=1, s=-2), "N/m": dict(kg=1, s=-2), "N s/m": dict(kg=1, s=-1),
    "V": dict(kg=1, m=2, s=-3, A=-1), "Ohm": dict(kg=1, m=2, s=-3, A=-2),
    "F": dict(kg=-1, m=-2, s=4, A=2), "C/N": dict(kg=-1, m=-1, s=3, A=1),
    "m/V": dict(kg=-1, m=-1, s=3, A=1), "Pa": dict(kg=1, m=-1, s=-2),
    "m2": dict(m=2), "m3": dict(m=3), "m3/s": dict(m=3, s=-1), "m2/s": dict(m=2, s=-1),
    "m3/(s Pa)": dict(kg=-1, m=4, s=1), "Pa s/m3": dict(kg=1, m=-4, s=-1),
    "m/(N s)": dict(kg=-1, s=1), "kg/m3": dict(kg=1, m=-3), "1/s": dict(s=-1),
    "1/s2": dict(s=-2), "rad/s": dict(s=-1), "Hz": dict(s=-1), "1/min": dict(s=-1), "deg": dict(),
    "m3/s2": dict(m=3, s=-2), "Pa/s": dict(kg=1, m=-1, s=-3),
}
UNIT_FACTOR = {"1/min": 1.0 / 60.0, "deg": math.pi / 180.0}


@dataclass(frozen=True)
class Port:
    """An input or output of an FMU (Real)."""

    name: str
    unit: str
    description: str
    start: float = 0.0
    #: outputs only: the inputs this output depends on at initialization
    init_depends: tuple = ()
    kind: str = "real"     # "real" or "int"


@dataclass
class FmuSpec:
    """Everything that defines one FMU; the single source of its variables."""

    model_name: str
    description: str
    params: Sequence[tuple]          # (prefix, record type), prefix '' or 'model.'
    inputs: Sequence[Port]
    outputs: Sequence[Port]
    create: Callable                 # create(records: dict[prefix -> record]) -> core
    initialize: Callable             # initialize(core, inputs list, start_time)
    step: Callable                   # step(core, inputs list, t, h) -> outputs list
    read: Callable                   # read(core) -> outputs list
    stop_time: float = 0.015         # one engine cycle at 8000 rpm
    step_size: float = 20e-6

    def variables(self):
        """(name, causality, kind, unit, start, min, max, description, record-prefix, field)."""
        out = []
        for prefix, rec in self.params:
            for f in fields(rec):
                m = f.metadata
                out.append(dict(name=prefix + f.name, causality="parameter", kind=m.get("kind", "real"),
                                unit=m["unit"], start=f.default, min=m["min"], max=m["max"],
                                description=f"{m['description']} [{m['source']}]", prefix=prefix,
                                field=f.name))
        for p in self.inputs:
            out.append(dict(name=p.name, causality="input", kind=p.kind, unit=p.unit, start=p.start,
                            min=None, max=None, description=p.description))
        for p in self.outputs:
            out.append(dict(name=p.name, causality="output", kind=p.kind, unit=p.unit, start=None,
                            min=None, max=None, description=p.description, init_depends=p.init_depends))
        return out


def plant_step(read):
    """The step of a plant core with two held inputs: ``core.step(u0, u1, h)``, then its
    outputs ``read(core)``."""
    def step(c, u, t, h):
        c.step(u[0], u[1], h)
        return read(c)
    return step


def plant_initialize(c, u, t0):
    """Initialize a plant core at rest from its two inputs."""
    c.reset(u[0], u[1])
