# Compiled declarations of linear.py (see camless_fmu/_compiled.py): C fields and typed locals.
cimport cython

cdef class AffineFlow:
    cdef dict __dict__
    cdef public object A, _cached, _eig, _eig2, _last
    cdef public int n
    cdef public double _last_h

    @cython.locals(a=double, b=double, c=double, d=double, e=double, f=double, g=double, k=double,
                   m=double, A=double, B=double, C=double, D=double, E=double, F=double, G=double,
                   K=double, M=double, x0=double, x1=double, x2=double, w0=double, w1=double, w2=double)
    cpdef tuple step(self, x, w, double h)

