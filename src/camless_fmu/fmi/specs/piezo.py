"""The PiezoElectrical FMU: ports and adapter onto :class:`~camless_fmu.physics.piezo.PiezoElectrical`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port, plant_step
from camless_fmu.physics.params import PiezoElectricalParams
from camless_fmu.physics.piezo import PiezoElectrical

__all__ = ["PIEZO"]

# -- piezo electrical stage ---------------------------------------------------------------------
def _pz_read(c: PiezoElectrical):
    return [c.V_z, c.i, c.dx_p, c.V_a]


PIEZO = FmuSpec(
    model_name="PiezoElectrical",
    description="Piezo stack electrical stage: sandwich model (R_0, I-layer R_a/C_a with hysteresis and "
                "creep, P-layer C_z, back charge D_y F_z), eqs. (1)-(5), or a discrete Preisach operator",
    params=[("", PiezoElectricalParams)],
    inputs=[Port("V_in", "V", "drive voltage of the amplifier"),
            Port("F_z", "N", "compressive force in the stack (from the mechanics)")],
    outputs=[Port("V_z", "V", "P-layer (internal) voltage"),
             Port("i", "A", "current drawn from the amplifier", init_depends=("V_in",)),
             Port("dx_p", "m", "free stroke of the stack, D_x V_z (eq. 4)"),
             Port("V_a", "V", "I-layer voltage (hysteresis state)")],
    create=lambda r: PiezoElectrical(r[""]),
    initialize=lambda c, u, t0: c.reset(V_in=u[0], F_z=u[1]),
    step=plant_step(_pz_read), read=_pz_read)
