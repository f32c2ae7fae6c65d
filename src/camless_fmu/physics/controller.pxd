# Compiled declarations of controller.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.observer cimport FlowDisturbanceObserver
from camless_fmu.physics.params.views cimport ControllerParamsView, ModelView
from camless_fmu.physics.sampling cimport Sampled
from camless_fmu.physics.timing cimport LoopTiming

cdef class CascadeController(Sampled):
    cdef public object _k, x_land, meas_prev, p_charge, _dob_nv
    cdef public FlowDisturbanceObserver dob
    cdef public list xp_hist
    cdef public double v_p_ref_prev, v_hat, e_int, e_hold, ex_int, d_hat, F_liftoff, _L1, _L2
    cdef public bint charging

    @cython.locals(m=ModelView, Ts=double, Q=double, v_mean=double, innov=double, dv=double, dp=double,
                   p_new=double, xp0=double, vv0=double, F0=double, seated=bint)
    cpdef _update_pressure(self, double x_p, double v_v, double x_v, double F_gas)

    @cython.locals(m=ModelView, p=ControllerParamsView, Ts=double, a_m=double, b_m=double, c_m=double,
                   d_m=double, lam2=double, lam_2=double, kappa=double, eta_o=double, Q_hold=double,
                   two_band=double, F_gas=double, dF_gas=double, a_hat=double, xp_meas=double,
                   vv_meas=double, x_meas=double, x_ref_host=double, tm=LoopTiming, hist=list,
                   on_seat=bint, n_v=int, lag=int, Q_m=double, rest=bint, j_ref=double, e_x=double,
                   e_v=double, e_a=double, v_land=double, s_o=double, Q=double, F_ff=double, Q_ff=double,
                   x_ref=double)
    cpdef double sample(self, double x_v_ref, double v_v_ref, double a_v_ref, double x_v, double v_v,
                        double x_p, double v_p, double t_ref=*, double t_x_sk=*, double t_x_v=*, t=*)

    @cython.locals(m=ModelView, p=ControllerParamsView, Ts=double, p_est=double, scale=double, target=double,
                   rate=double, dp=double)
    cpdef double _charge(self, double Q, double x_ref)

    @cython.locals(m=ModelView, ob=FlowDisturbanceObserver, F=double)
    cpdef double _load_at_liftoff(self, double v_v)

    @cython.locals(m=ModelView, p=ControllerParamsView, Ts=double, eta_i=double, eta_h=double, kappa=double,
                   gb_i=double, neg_c_n=double, neg_W=double, half_hold=double, hold_rate=double,
                   v_ref=double, a_ref=double, lam=double, e=double, s_i=double, GAx=double, V=double,
                   xff=double)
    cpdef double inner(self, double x_ref, double x_p, double v_p, x_ff=*)
