# Compiled declarations of servo.py (see camless_fmu/_compiled.py).
from camless_fmu.physics.servo cimport ServoValve

cpdef list _sv_read(ServoValve c)
