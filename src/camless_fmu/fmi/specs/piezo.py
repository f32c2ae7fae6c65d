"""The PiezoElectrical FMU: ports and adapter onto :class:`~camless_fmu.physics.piezo.PiezoElectrical`."""

from __future__ import annotations

from camless_fmu.fmi.spec import FmuSpec, Port, StampedCore, plant_initialize, plant_read, plant_step
from camless_fmu.physics.timing import NO_STAMP
from camless_fmu.physics.params import PiezoElectricalParams, hold_point
from camless_fmu.physics.piezo import PiezoElectrical

__all__ = ["PIEZO"]

# -- piezo electrical stage ---------------------------------------------------------------------
def _pz_read(c: PiezoElectrical, stamp: float):
    return [c.V_z, c.i, c.dx_p, c.V_a, stamp]


PIEZO = FmuSpec(
    model_name="PiezoElectrical",
    description="Piezo stack electrical stage: sandwich model (R_0, I-layer R_a/C_a with hysteresis and "
                "creep, P-layer C_z, back charge D_y F_z), eqs. (1)-(5), or a discrete Preisach operator",
    params=[("", PiezoElectricalParams)],
    inputs=[Port("V_in", "V", "drive voltage of the amplifier (start: the nominal hold voltage)",
                 start=hold_point()["V_in"]),
            Port("F_z", "N", "compressive force in the stack (from the mechanics)"),
            Port("t_V_in", "s", "time stamp of V_in: the controller sample time at which it was computed",
                 start=NO_STAMP)],
    outputs=[Port("V_z", "V", "P-layer (internal) voltage", init_depends=("V_in",)),
             Port("i", "A", "current drawn from the amplifier", init_depends=("V_in",)),
             Port("dx_p", "m", "free stroke of the stack, D_x V_z (eq. 4)", init_depends=("V_in",)),
             Port("V_a", "V", "I-layer voltage (hysteresis state)"),
             Port("t_dx_p", "s", "time stamp of dx_p: the t_V_in of the voltage it reflects", init_depends=("t_V_in",))],
    create=lambda r: StampedCore(PiezoElectrical(r[""])),
    initialize=plant_initialize,
    step=plant_step(_pz_read), read=plant_read(_pz_read))
