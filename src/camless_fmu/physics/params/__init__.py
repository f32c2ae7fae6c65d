"""Parameter records: the one place where the nominal actuator is defined.

``base`` holds the field and the range check, ``plant`` the records of the plant FMUs,
``control`` those of the controllers and their model; everything is imported from here.

Every quantity is SI. Each field carries its unit, its valid range and its source in the field
metadata; :func:`describe` turns a record into rows for the documentation, and the FMU wrappers
turn the same metadata into parameters with ``unit``, ``min`` and ``max`` in their model
descriptions. A record checks its ranges when it is built (``ParameterError`` names the field,
the value and the range) and is frozen afterwards; :func:`dataclasses.replace` makes a variant.

The paper gives no numbers. Sources used below:

* ``stack``: a commercial 150 V co-fired piezo stack datasheet (10 uF, 51 N/um, 70 um free
  stroke at 150 V).
* ``paper``: Mercorelli & Werner, text of section II (R_a > 1 MOhm below V_h, < 1 kOhm above)
  and section V (700 N peak gas force, Ts = 20 us).
* ``oil``: standard mineral hydraulic oil.
* ``estimate``: chosen here; the reason is given in the field description and in
  ``docs/model.md``.
"""

from __future__ import annotations

from camless_fmu.physics.params.base import ParameterError, describe, with_overrides
from camless_fmu.physics.params.control import ControllerModel, ControllerParams, PIDParams
from camless_fmu.physics.params.plant import (HydraulicParams, LiftProfileParams, PiezoElectricalParams,
                                              SensorParams, ServoValveParams)

__all__ = ["ParameterError", "PiezoElectricalParams", "ServoValveParams", "HydraulicParams", "LiftProfileParams",
           "ControllerParams", "PIDParams", "ControllerModel", "SensorParams", "describe", "with_overrides"]
