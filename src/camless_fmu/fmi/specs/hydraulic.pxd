# Compiled declarations of hydraulic.py (see camless_fmu/_compiled.py).
from camless_fmu.physics.hydraulic cimport HydraulicPlant

cpdef list _hy_read(HydraulicPlant c)
