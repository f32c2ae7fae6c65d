# Compiled declarations of slave_core.py (see camless_fmu/_compiled.py).
cimport cython

cdef class SpecSlaveCore:
    cdef dict __dict__
    cdef public object _core, _failed, _init_failed, _vrs_ok, _step, _in_slice, _out_slice, _phase
    cdef public object _real_inputs
    cdef public list _vals
    cdef public double _time, _start_time, _h_ok
    cdef public bint _init_dirty

    @cython.locals(v=list)
    cpdef _set_reals(self, vrs, values)

    @cython.locals(v=list)
    cpdef list _get_floats(self, vrs)

    @cython.locals(t0=double, tol=double, v=list, u=list)
    cpdef bint do_step(self, double current_time, double step_size)

cdef inline bint _finite(double x)
