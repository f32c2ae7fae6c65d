"""The PiezoElectrical FMU: ports and adapter onto :class:`~camless_fmu.physics.piezo.PiezoElectrical`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port, plant_initialize, plant_step
from camless_fmu.physics.params import PiezoElectricalParams
from camless_fmu.physics.rest import hold_point
from camless_fmu.physics.piezo import PiezoElectrical

__all__ = ["PIEZO"]

# -- piezo electrical stage ---------------------------------------------------------------------
def _pz_read(c: PiezoElectrical):
    return [c.V_z, c.i, c.dx_p, c.V_a]


_REST = hold_point()


PIEZO = FmuSpec(
    model_name="PiezoElectrical",
    description="Piezo stack electrical stage: sandwich model (R_0, I-layer R_a/C_a with hysteresis and "
                "creep, P-layer C_z, back charge D_y F_z), eqs. (1)-(5), or a discrete Preisach operator",
    params=[("", PiezoElectricalParams)],
    inputs=[Port("V_in", "V", "drive voltage of the amplifier (start: the nominal hold voltage)",
                 start=_REST["V_in"]),
            Port("F_z", "N", "compressive force in the stack (from the mechanics; start: its value at the "
                 "nominal hold point)", start=_REST["F_z"])],
    outputs=[Port("V_z", "V", "P-layer (internal) voltage", init_depends=("V_in",)),
             Port("i", "A", "current drawn from the amplifier", init_depends=("V_in",)),
             Port("dx_p", "m", "free stroke of the stack, D_x V_z (eq. 4)", init_depends=("V_in",)),
             Port("V_a", "V", "I-layer voltage (hysteresis state)")],
    create=lambda r: PiezoElectrical(r[""]),
    initialize=plant_initialize,
    step=plant_step(_pz_read), read=_pz_read)
