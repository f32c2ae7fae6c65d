# Compiled declarations of gas.py (see camless_fmu/_compiled.py).
cpdef double gas_force(double F_peak, double x_gas, double x_v)
