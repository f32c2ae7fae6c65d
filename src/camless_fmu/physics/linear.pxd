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

    @cython.locals(l1=double, l2=double, v00=double, v01=double, v10=double, v11=double, i00=double,
                   i01=double, i10=double, i11=double, e1=double, e2=double, c1=double, c2=double,
                   x0=double, x1=double, w0=double, w1=double)
    cpdef tuple _step_uncached2(self, x, w, double h)


cdef class Scalar:
    cdef public object f
    cpdef double value(self, double t)

cdef class _FirstComponent(Scalar):
    cdef public double l1, l2, v00, v01, z1, z2, g1, g2, x0, bound

    @cython.locals(e1=double, e2=double)
    cpdef double value_at(self, double t)

    cpdef double value(self, double t)

@cython.locals(g_lo=double, g_hi=double, t=double, g_t=double, side=int)
cpdef double _bisect(Scalar g, double t_lo, double t_hi, double tol, int max_iter)
