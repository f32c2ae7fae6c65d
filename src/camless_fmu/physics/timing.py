"""Host-independent timing of the sampled loop: the loop delay found from the physical signals.

A host decides in which order the FMUs step, and every connection a schedule delays adds a
communication step to the loop. With Gauss-Seidel, controller first, the drive voltage V(k)
computed from the measurements at t_k acts over [t_k, t_k+1] and the piezo position measured
at t_k+1 reflects it: the ideal sampled loop, a lag of one sample. Jacobi delays every
connection: the piezo position reflects V(k) two samples later than in the ideal loop, the
valve three. Any Gauss-Seidel order lies between the two (a connection is delayed when its
destination steps before its source).

The controller finds the extra delay of its inner loop, ``n_p`` samples (0 to 3), from its own
commands and the measured piezo state alone (:class:`LoopTiming`): a bank of one-step
predictors on its model of the piezo/servo mechanics (:class:`InnerPredictor`), one per
candidate delay ``d``, each driven by the P-layer voltage applied ``d`` samples before the
nominal one::

    x^(k | d) = Phi x(k-1) + Gamma (0, K_x b y(k-1-d) / a_n)
    J_d(k) = mu J_d(k-1) + |v(k) - v^(k | d)|^2 + omega_n^2 |x(k) - x^(k | d)|^2

The candidate with the smallest weighted error explains the measurements; a change needs an
error half that of the current choice (no hunting while nothing moves: in the dwell every
candidate predicts the same).

The valve's lag behind the servo position is not observable from the valve's smooth response
(a one-sample shift of the flow changes the velocity by a second-order term); it is 0 or 1
sample in every Gauss-Seidel order and 1 under Jacobi (whose inner delay of 2 no Gauss-Seidel
order has). So ``n_v = n_p + 1`` for ``n_p >= 2`` and ``n_v = n_p + 1/2`` otherwise: half a
sample off in every order, where a whole sample too few makes the loop oscillate
(docs/model.md 5.7).

Committed voltages are bridged by a Smith predictor in its unbiased form
(:meth:`LoopTiming.piezo_path`): the measured state plus the change the model's own parallel
run made over the last ``n_p`` samples, so that a model whose gain differs from the plant's
adds no steady offset (starting the model from the measurement would drift to the model's
equilibrium). The valve state is predicted over ``n_v`` samples on the model of Fig. 7
(:class:`OuterPredictor`), and the reference is taken at the instant the command acts by its
Taylor series (:func:`advance_reference`).

What no signal can tell: whether the reference of a sample holds at the instant of the
valve measurement or a sample apart (a Gauss-Seidel order that steps the lift profile and the
valve plant on different sides of the controller). Shifting the reference by a step and moving
the profile across the controller in the order give the controller the same inputs, so the
offset is unobservable; ``reference_lead`` (samples, default 0) states it.
"""

from __future__ import annotations

from camless_fmu.physics.linear import AffineFlow
from camless_fmu.physics.params.views import ModelView

__all__ = ["LoopTiming", "InnerPredictor", "OuterPredictor", "advance_reference"]


class InnerPredictor:
    """The controller's model of the piezo/servo mechanics, stepped over committed inputs.

    ``a_n x'' + b_n x' + c_n x = K_x b y``, y the P-layer voltage (the free stroke b y), with y
    held over each sample: exact discretisation at Ts.
    """

    def __init__(self, a_n: float, b_n: float, c_n: float, K_x: float, b: float, Ts: float):
        self.flow = AffineFlow([[0.0, 1.0], [-c_n / a_n, -b_n / a_n]])
        self.gain = K_x * b / a_n
        self.Ts = Ts
        self.omega2 = c_n / a_n

    def step(self, x: float, v: float, y: float):
        """The state one sample after (x, v) with the P-layer voltage y held."""
        return self.flow.step((x, v), (0.0, self.gain * y), self.Ts)

    def predict(self, x: float, v: float, y_newest_first, n: int):
        """States after each of the ``n`` most recent inputs (``y_newest_first[0]`` the last
        one), oldest first: ``[(x, v) after one, ..., after all n]``; ``[]`` for n = 0."""
        out = []
        for i in range(min(n, len(y_newest_first)) - 1, -1, -1):
            x, v = self.flow.step((x, v), (0.0, self.gain * y_newest_first[i]), self.Ts)
            out.append((x, v))
        return out


class LoopTiming:
    """The loop delay the host adds, found from the commands and the measured piezo state.

    ``n_p``: extra samples before a voltage shows in the measured piezo position (0 in the ideal
    loop); ``n_v``: the same for the valve (``n_p + 1/2`` or ``n_p + 1``, module docstring);
    ``lead_ref``: how far the reference leads the measurements [s] (``reference_lead`` Ts).
    """

    #: candidate extra delays of the inner loop: 0 .. CANDIDATES - 1 samples
    CANDIDATES = 4
    #: histories are kept this long (samples)
    MAX_LAG = 8
    #: forgetting factor of the prediction errors (a memory of 200 samples, 4 ms)
    FORGET = 0.995
    #: a new candidate must explain the measurements this much better than the current one
    SWITCH = 0.5

    def __init__(self, Ts: float, model: InnerPredictor, reference_lead: float = 0.0, identify: bool = True):
        self.Ts, self.model = Ts, model
        self.reference_lead = reference_lead
        self.identify_delay = identify
        self.reset()

    def reset(self):
        self.n_p = 0
        self.n_v = 0.0
        self.lead_ref = self.reference_lead * self.Ts
        self.J = [0.0] * self.CANDIDATES
        self.prev = None          # the measured piezo state of the last sample
        self.parallel = []        # the model's own run, newest first: (x, v) after each input

    def get_state(self):
        return dict(n_p=self.n_p, n_v=self.n_v, J=list(self.J), prev=self.prev, parallel=list(self.parallel))

    def set_state(self, s):
        self.n_p, self.n_v, self.J = int(s["n_p"]), float(s["n_v"]), [float(x) for x in s["J"]]
        self.prev = None if s["prev"] is None else tuple(s["prev"])
        self.parallel = [tuple(x) for x in s["parallel"]]

    def update(self, x_p: float, v_p: float, y_hist):
        """One sample: score every candidate delay on the measured piezo state ``(x_p, v_p)``,
        ``y_hist`` the P-layer voltages applied, newest first; sets ``n_p`` and ``n_v``."""
        if self.identify_delay and self.prev is not None and len(y_hist) >= self.CANDIDATES:
            x0, v0 = self.prev
            w2, J, mu = self.model.omega2, self.J, self.FORGET
            for d in range(self.CANDIDATES):
                xd, vd = self.model.step(x0, v0, y_hist[d])
                J[d] = mu * J[d] + (v_p - vd) * (v_p - vd) + w2 * (x_p - xd) * (x_p - xd)
            best = 0
            for d in range(1, self.CANDIDATES):
                if J[d] < J[best]:
                    best = d
            if J[best] < self.SWITCH * J[self.n_p]:
                self.n_p = best
        self.prev = (x_p, v_p)
        self.n_v = self.n_p + (1.0 if self.n_p >= 2 else 0.5) if self.identify_delay else 0.0

    def commit(self, y: float, x_start: float):
        """Step the parallel model with the P-layer voltage ``y`` just applied (it starts at rest
        at ``x_start``)."""
        par = self.parallel
        if not par:
            par.append((x_start, 0.0))
        par.insert(0, self.model.step(par[0][0], par[0][1], y))
        if len(par) > self.MAX_LAG + 1:
            par.pop()

    def piezo_path(self, x_p: float, v_p: float) -> list:
        """The piezo states after each of the ``n_p`` committed voltages, oldest first: the
        measured state plus the change of the parallel model over the same inputs."""
        par = self.parallel
        n = self.n_p if self.n_p < len(par) else len(par) - 1
        if n <= 0:
            return []
        x0, v0 = par[n]
        return [(x_p + par[n - j][0] - x0, v_p + par[n - j][1] - v0) for j in range(1, n + 1)]


def advance_reference(x: float, v: float, a: float, j: float, tau: float):
    """The reference ``tau`` seconds later (or earlier) by its Taylor series to the jerk."""
    if tau == 0.0:
        return x, v, a
    return (x + tau * (v + tau * (0.5 * a + tau * j / 6.0)),
            v + tau * (a + 0.5 * tau * j),
            a + tau * j)


class OuterPredictor:
    """The controller's model of the valve (Fig. 7), stepped over the servo positions to come.

    States (x_v, v_v, a_v): with the pressure eliminated through the mechanical block,
    ``V_M A_AK p = T_M a + v + V_M F``, the hydraulic block gives::

        T_M a' = V_M A_AK V_H (Q - A_e v) / T_H - (T_M a + v + V_M F) / T_H - a,
        Q = K_q (x_sk - x_null)

    integrated with four Euler sub-steps per sample (Ts / T_H = 0.1), from the measured
    position and velocity and the estimated acceleration; a fraction of a sample is its share
    of the sub-steps. On the seat the position and velocity stay 0 while ``a`` (the
    acceleration of the free valve, from the pressure) is negative; the prediction lifts off
    when it turns positive.
    """

    SUBSTEPS = 4

    def __init__(self, m, Ts: float):
        self.m, self.Ts = m, Ts
        self._m = ModelView(m)   # what predict reads
        self.A_e = m.A_AK + m.K2Lidx

    def predict(self, x: float, v: float, a: float, F: float, x_sk_seq, d: float = 0.0, n: float = -1.0):
        """Over ``n`` samples (default: one per servo position), the servo at ``x_sk_seq[i]``
        during sample i (the last one held); ``d`` [m3/s] is the estimated flow disturbance,
        added to the modelled flow."""
        m, h = self._m, self.Ts / self.SUBSTEPS
        g = m.V_M * m.A_AK * m.V_H / m.T_H
        total = len(x_sk_seq) * self.SUBSTEPS if n < 0.0 else int(round(n * self.SUBSTEPS))
        last = len(x_sk_seq) - 1
        for i in range(total):
            j = i // self.SUBSTEPS
            Q = m.K_q * (x_sk_seq[j if j < last else last] - m.x_sk_null) + d
            da = (g * (Q - self.A_e * v) - (m.T_M * a + v + m.V_M * F) / m.T_H - a) / m.T_M
            x, v, a = x + h * v, v + h * a, a + h * da
            if x <= 0.0 and v <= 0.0:
                x, v = 0.0, 0.0    # on the seat: a is the acceleration it would have if free
        return x, v, a
