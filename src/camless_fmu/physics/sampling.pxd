# Compiled declarations of sampling.py (see camless_fmu/_compiled.py).
cimport cython
from camless_fmu.physics.params.views cimport ModelView, StageView
from camless_fmu.physics.timing cimport InnerPredictor, LoopTiming, OuterPredictor

cdef class Sampled:
    cdef dict __dict__
    cdef public object m, p, x_p_ref_prev, y_play, a_ref_prev, v_prev
    cdef public ModelView _m
    cdef public StageView _p
    cdef public LoopTiming timing
    cdef public InnerPredictor predictor
    cdef public OuterPredictor outer_predictor
    cdef public list y_hist
    cdef public double Ts, V_in, _Vh, _deadband, _half_band, Q_th_ref, x_sk_ref, x_p_ref, s_outer, s_inner
    cdef public double F_gas_model, pred_d, p_hat, _x_rest, _gas_peak, comp, _ramp_step, _ramp_now
    cdef public long k
    cdef public int q, rested
    cdef public long _hb
    cdef public bint gas_armed, saturated, holding, _gas_ff, _branch_play
    cdef public object _dir_prev

    @cython.locals(m=ModelView)
    cpdef double gas_model(self, double x_v, double v_ref)

    @cython.locals(m=ModelView)
    cpdef double _gas_force(self, double x)

    @cython.locals(j_ref=double, rest=bint)
    cpdef tuple _timed_inputs(self, bint retime, double x_v_ref, double v_v_ref, double a_v_ref, double x_v,
                              double v_v, double x_p, double v_p, double a_hat, double F_gas)

    cpdef bint at_rest(self, double x_ref, double v_ref)

    @cython.locals(t=LoopTiming)
    cpdef long _learn_delay(self)

    @cython.locals(tm=LoopTiming, W=double, path=list, x_sk=list)
    cpdef tuple _retime(self, double x_ref, double v_ref, double a_ref, double j_ref, double x_v, double v_v,
                        double a_v, bint rest, double x_p, double v_p, double F_gas)

    @cython.locals(c=double, r=double, hb=long)
    cpdef double _compensate(self, double u)

    cpdef _branch(self, double u)

    @cython.locals(x=double)
    cpdef _branch_from_motion(self)

    @cython.locals(p=StageView, V=double, V_sat=double, y=double, h=list)
    cpdef double _drive(self, double u)

    @cython.locals(Vh=double, y=double)
    cpdef double _track_play(self, double V)

    cpdef double sample(self, double x_v_ref, double v_v_ref, double a_v_ref, double x_v, double v_v,
                        double x_p, double v_p)

