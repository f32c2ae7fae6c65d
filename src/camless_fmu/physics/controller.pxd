# Compiled declarations of controller.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.learning cimport CycleLearning
from camless_fmu.physics.observer cimport FlowDisturbanceObserver
from camless_fmu.physics.params.views cimport ControllerParamsView, ModelView
from camless_fmu.physics.phases cimport Additions, LawGains, SampleData
from camless_fmu.physics.sampling cimport Sampled
from camless_fmu.physics.timing cimport LoopTiming

cdef class CascadeController(Sampled):
    cdef public object x_land, meas_prev, p_charge, _dob_nv, v_ref_prev, phase
    cdef public FlowDisturbanceObserver dob
    cdef public CycleLearning learner
    cdef public LawGains g
    cdef public Additions on
    cdef public SampleData s
    cdef public tuple phases
    cdef public list xp_hist
    cdef public double v_p_ref_prev, v_hat, e_int, e_hold, ex_int, d_hat, F_liftoff, _L1, _L2, _a_hat
    cdef public bint charging
    cdef public long held, settle_now

    @cython.locals(s=SampleData, F_gas=double, Q=double, Q_ff=double, s_o=double)
    cpdef double sample(self, double x_v_ref, double v_v_ref, double a_v_ref, double x_v, double v_v,
                        double x_p, double v_p)

    cpdef _phase(self, SampleData s)

    @cython.locals(m=ModelView)
    cpdef double _invert_and_drive(self, double Q, double Q_ff, SampleData s)

    @cython.locals(m=ModelView, p=ControllerParamsView, F_gas=double, hist=list, on_seat=bint)
    cpdef double _estimate(self, double x_v_ref, double v_v_ref, double x_v, double v_v, double x_p)

    @cython.locals(m=ModelView, Ts=double, g=LawGains, Q=double, v_mean=double, innov=double, dv=double,
                   dp=double, p_new=double, xp0=double, vv0=double, F0=double, seated=bint)
    cpdef _update_pressure(self, double x_p, double v_v, double x_v, double F_gas)

    @cython.locals(m=ModelView, p=ControllerParamsView, tm=LoopTiming, hist=list, n_v=double, lag=double, i=int,
                   f=double, x_seen=double, Q_m=double)
    cpdef _observe_disturbance(self, double v_v, bint on_seat, double F_gas)

    @cython.locals(m=ModelView, ob=FlowDisturbanceObserver, F=double)
    cpdef double _load_at_liftoff(self, double v_v)

    @cython.locals(g=LawGains, m=ModelView, s_o=double, Q=double)
    cpdef tuple outer_law(self, double e_x, double e_v, double e_a, SampleData s)

    @cython.locals(g=LawGains, p=ControllerParamsView, Ts=double, lam=double, dv_ref=double, s_o=double, Q=double)
    cpdef tuple _velocity_law(self, double e_v, double e_a, SampleData s)

    @cython.locals(g=LawGains, m=ModelView, F_ff=double)
    cpdef double feedforward(self, SampleData s)

    @cython.locals(p=ControllerParamsView, v_land=double)
    cpdef tuple landing_errors(self, SampleData s)

    @cython.locals(p=ControllerParamsView, f=double)
    cpdef aim_above_seat(self, SampleData s)

    @cython.locals(m=ModelView, p=ControllerParamsView, Ts=double, p_est=double, scale=double, target=double,
                   rate=double, dp=double)
    cpdef double charge(self, double Q, double x_ref)

    @cython.locals(g=LawGains, m=ModelView, p=ControllerParamsView, Ts=double, v_ref=double, a_ref=double,
                   lam=double, e=double, kappa=double, s_i=double, GAx=double, V=double)
    cpdef double inner(self, double x_ref, double x_p, double v_p, x_ff=*)

    @cython.locals(g=LawGains)
    cpdef _integrate_inner(self, double e, bint on=*)
