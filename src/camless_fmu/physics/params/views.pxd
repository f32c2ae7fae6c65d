"""C fields of the views (views.py): each name of ``NAMES``, typed by its record field's kind."""

cdef class _View:
    cdef public object record

cdef class PiezoView(_View):
    cdef public double C_z, C_a, R_a_high, R_a_low, V_h, R_0, D_x, D_y
    cdef public double K_x, V_max, coupling_k2
    cdef public long hysteresis_model, preisach_cells
    cdef public bint start_charged

cdef class ServoView(_View):
    cdef public double M_p, K_x, K, D, W, M_SK, K_SK, D_SK
    cdef public double D_oil, a_n, b_n, c_n

cdef class HydraulicView(_View):
    cdef public double m_v, T_M, V_chamber, bulk_modulus, G_p, A_AK, K2Lidx, p_S
    cdef public double C_d, w, rho, x_sk_null, flow_force_compensation, F_gas_peak, x_gas, gas_variation
    cdef public double K_flow_force, K_q, T_H, V_H, V_M, d_v
    cdef public long gas_seed

cdef class LiftView(_View):
    cdef public double rpm, lift, opening_angle, duration

cdef class ModelView(_View):
    cdef public double a_n, b_n, c_n, K_x, W, b_hyst, a_hyst, T_H
    cdef public double T_M, V_H, V_M, A_AK, K2Lidx, K_q, x_sk_null, F_gas_peak
    cdef public double x_gas, p_S, c_m, d_m

cdef class StageView(_View):
    cdef public double Ts, branch_deadband, hold_opening, seat_band, landing_speed, V_min, V_max
    cdef public bint hysteresis_compensation, gas_feedforward, power_on_start, branch_from_play, delay_compensation
    cdef public double reference_lead
    cdef public long hold_branch

cdef class ControllerParamsView(StageView):
    cdef public long method, accel_estimate, observer_flow, dob_order
    cdef public double eta_outer, lambda_outer, integral_outer, eta_inner, lambda_inner, integral_inner, omega_observer, omega_dob
    cdef public double landing_margin, landing_height, dob_lag_exponent, dob_limit, liftoff_lift, liftoff_lag_exponent, liftoff_pull, inner_accel_ff, hold_integral, eta_hold, hold_settle, hold_ramp
    cdef public bint disturbance_observer, dob_in_landing, paper_law, hold, set_down, load_capture, load_model
    cdef public bint inner_ff_reference
    cdef public long outer_surface, learning_lead
    cdef public bint learning
    cdef public double learning_gain, learning_cutoff, learning_forgetting, learning_limit, learning_landing_margin, learning_charge, learning_settle

cdef class PIDParamsView(StageView):
    cdef public double kp_outer, ki_outer, kd_outer, kp_inner, ki_inner, kd_inner
