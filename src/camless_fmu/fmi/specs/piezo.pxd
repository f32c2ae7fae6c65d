# Compiled declarations of piezo.py (see camless_fmu/_compiled.py).
from camless_fmu.physics.piezo cimport PiezoElectrical

cpdef list _pz_read(PiezoElectrical c)
