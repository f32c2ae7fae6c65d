"""Learning from the cycles: a correction of the reference, learned from the error of past events.

An engine valve repeats its event every cycle, and so does most of its tracking error: the
transient after the lift-off, the lag of the outer loop behind the reference's acceleration, a
plant that differs from the controller's model. An iterative learning update (ILC) removes the
part that repeats: the error of event j, indexed by the event's progress, corrects the position
reference the outer law tracks in event j + 1 (docs/model.md 5.11 derives it).

**Index.** The sample ``n`` of an event counts from the first sample in which the reference has
left its rest. The reference of the last event, ``X[i]``, is kept with its correction, one point
a sample. In the next event the progress ``g`` is where ``X`` takes the present reference,
``X(g) = x_ref`` (linear between its points), on the branch the reference is on (rising until
its velocity turns negative, then falling)::

    g(n) = i + (x_ref(n) - X[i]) / (X[i+1] - X[i]),   X[i] <= x_ref(n) <= X[i+1] on the branch   (L1)

so the correction follows a change of engine speed from the first sample of the event: at the
speed of the last event ``g = n`` (up to the fraction of a sample by which the event starts off
the sampling grid), 6000 rpm after 8000 rpm gives ``g = 0.75 n``. Within 5 % of the last lift,
where the lift does not tell the progress, ``g`` advances at the rate ``rho = dg/dn`` found on
the branch. A lift that differs from the last event's by more than 1 % clears what was learned
(its progress is not the old event's at the same lift); the opening angle changes nothing (the
index starts where the reference leaves its rest).

**Application.** In flight (from the sample in which the controller sees the valve move until
the reference rests again) the learned correction at the progress of the sample is added to the
position reference of the outer law, nothing to its derivatives::

    x_ref(n) <- x_ref(n) + u_j(g(n))                                                           (L2)

so the valve follows ``u`` through the outer loop as designed, ``T(s) = eta lambda^2 /
((s + eta)(s + lambda)^2)`` (docs/model.md 5.11), a low-pass without resonance; feeding
``u'``, ``u''``, ``u'''`` forward as well would make ``T`` close to 1 but excites the hysteresis
branch and the lift-off, whose responses are not those of a linear loop.

Before the lift-off the correction cannot act on the valve, which its seat holds; what it
learned there (from the error ``m`` samples later, just after the lift-off) says whether the
valve lifted off late. With ``learning_charge = kappa`` the lift-off charge (docs/model.md 5.9)
takes that part of it, where it raises the reference, on its own reference::

    p*(n) = p_S ((x_ref(n) + kappa max(u_j(g(n)), 0)) / liftoff_lift)^(1/3) ...               (L6)

so a valve that lifted off late is charged sooner in the next event; one that lifted off early
is left to the charge as designed (its correction is not taken: lowering the charge from
event to event moved the lift-off by whole samples back and forth on the nominal plant). The
controller takes it only where its inner loop is less than two samples late (under Jacobi the
lift-off, seen a sample late, makes it overshoot), and there, from the dwell after the second
learned event on, holds each dwell so that it ends in one state (``learning_settle``, :class:`~camless_fmu.physics.phases.HoldPhase`).

**Update** (at the end of event j, on its own samples)::

    u_j+1[n] = sat( Q{ (1 - f) u_j[n] + gamma e_j[n + m] } ),   |sat(u)| <= u_max                (L3)

``u_j[n]`` the correction applied at sample ``n`` of event j (the learned one where it cannot act,
before the lift-off: there it only decays by ``1 - f``, and ``Q`` does not pull it towards zero at
the lift-off), ``e_j[n]``
the error measured at that sample against the target the controller hands over (0 while the
valve sits; recorded for ``m`` samples after the event too), ``gamma`` the learning gain, ``m``
the lead (the error shows a correction that many samples later), ``f`` the forgetting factor (a
correction that the error does not renew decays by ``1 - f`` per event: a bound against a
disturbance that does not repeat). ``Q`` is a first-order low-pass run forwards from zero before
the event and then backwards from its last value (the signal held beyond the end)::

    y[n] = a y[n-1] + (1 - a) v[n],   Q{v}[n] = a Q{v}[n+1] + (1 - a) y[n],   a = exp(-2 pi f_Q Ts)
    Q(e^jw) = (1 - a)^2 / |1 - a e^-jw|^2   (real: no phase)                                  (L4)

**Convergence.** With ``T`` the transfer from the correction to the valve position, the repeating
part of the error converges (frequency by frequency, for events long against the filter) if::

    |Q(e^jw)| |(1 - f) - gamma e^(j w m) T(e^jw)| < 1   for every w up to pi / Ts               (L5)

and the error left at a frequency is ``(1 - (1 - f) Q) / (1 - (1 - f) Q + gamma Q e^jwm T)`` of
the error without learning: ``Q`` gives up what lies above its corner.
"""

from __future__ import annotations

import math

__all__ = ["CycleLearning", "LandingTarget", "zero_phase_lowpass"]


def zero_phase_lowpass(v, a: float) -> list:
    """The Q-filter (L4): the first-order low-pass of pole ``a`` run forwards over ``v`` from zero,
    then backwards from its last value."""
    b = 1.0 - a
    y, out = 0.0, []
    for x in v:
        y = a * y + b * x
        out.append(y)
    for i in range(len(out) - 1, -1, -1):
        y = a * y + b * out[i]
        out[i] = y
    return out


class LandingTarget:
    """Where the learning wants the valve at the end of the closing stroke and after it.

    Below ``height`` (``landing_height``) on the closing stroke the target is the reference
    raised by ``margin (1 - x_ref / height)`` (``learning_landing_margin``); after the event,
    for the samples of the tail, ``margin`` coming down at ``speed`` (``landing_speed``). The
    learned end of the stroke leaves the valve higher than the law's own aim (``landing_margin``):
    the set-down, not the learned stroke, puts it on its seat (a valve that the learning made
    follow the law's aim of 10 um closely grazed the seat under Jacobi). Without the set-down
    (``margin = 0``) the target is the reference, and 0 after the event.
    """

    def __init__(self, margin: float, height: float, speed: float, Ts: float):
        self.margin, self.height, self.step = margin, height, speed * Ts

    @classmethod
    def of(cls, p):
        """The target of the controller parameters ``p``."""
        return cls(p.learning_landing_margin if p.set_down else 0.0, p.landing_height, p.landing_speed, p.Ts)


class CycleLearning:
    """The learned correction of the reference (module docstring): what the last event taught,
    and the event under way. :meth:`step` once a sample; the update runs at each event's end."""

    #: an event longer than this many samples is not learned from (a reference that never rests)
    MAX_SAMPLES = 100_000
    #: within this fraction of the last lift the progress advances at its rate (L1)
    PEAK_BAND = 0.05
    #: a lift that differs by more than this fraction from the last one clears the correction
    LIFT_TOLERANCE = 0.01

    def __init__(self, Ts: float, gain: float, lead: int, cutoff: float, forgetting: float, limit: float,
                 landing: LandingTarget | None = None, charge: float = 0.0):
        self.Ts = Ts
        self.charge = charge
        self.landing = landing or LandingTarget(0.0, 1.0, 0.0, Ts)
        self.gain = gain
        self.lead = int(lead)
        self.delay = 0        # the loop's extra delay the lead grows by [samples] (set each sample)
        self.a = math.exp(-2.0 * math.pi * cutoff * Ts)
        self.keep = 1.0 - forgetting
        self.limit = limit
        self.u_seen = 0.0     # the correction at the progress of the last sample, applied or not [m]
        self.reset()

    def reset(self):
        """Nothing learned, no event under way."""
        # what the last event taught, one point a sample of that event
        self.u = []           # the correction [m]
        self.X = []           # the event's reference [m]
        self.peak = 0         # the index of its peak
        self.lift = 0.0       # its peak [m]
        self.events = 0       # events learned from since the last reset or change of lift
        self._start_event()
        self.active = False
        self.charge_lift = 0.0  # what the lift-off charge adds to its reference this sample [m] (L6)

    def _start_event(self):
        self.active = True
        self.n = 0            # the event's samples so far
        self.tail = 0         # samples recorded after the event
        self.g = 0.0          # progress on the last event's grid [its samples]
        self.g0 = 0.0         # the progress at the first sample matched by the lift
        self.n0 = -1          # that sample (-1: none yet)
        self.rate = 1.0       # grid samples per sample
        self.cursor = 0       # where on the grid the search for the lift starts
        self.rising = True
        self.e_now = []       # the errors of the event [m], and of its tail
        self.u_now = []       # the corrections applied in it [m]
        self.x_now = []       # its reference [m]

    # -- state -------------------------------------------------------------------------------
    _STATE = ("u", "X", "peak", "lift", "events", "active", "n", "tail", "g", "g0", "n0", "rate", "cursor",
              "rising", "e_now", "u_now", "x_now")

    def get_state(self) -> dict:
        """A snapshot (the lists copied)."""
        return {k: (list(v) if isinstance(v, list) else v) for k in self._STATE for v in [getattr(self, k)]}

    def set_state(self, s: dict):
        for k in self._STATE:
            v = s[k]
            setattr(self, k, list(v) if isinstance(v, list) else v)

    @property
    def norm(self) -> float:
        """RMS of the learned correction over its event [m] (0 before anything is learned)."""
        u = self.u
        return math.sqrt(sum(x * x for x in u) / len(u)) if u else 0.0

    # -- one sample --------------------------------------------------------------------------
    def sample(self, rest: bool, seated: bool, x_ref: float, v_ref: float, x_v: float, delay: int = 0) -> float:
        """The learning's part of a controller's sample: the reference as the host gave it (and
        whether it rests), whether the valve still sits (the charge before the lift-off), the
        measured lift. Returns the correction of the reference the outer law tracks [m], 0
        unless the valve is in flight; the error against :meth:`target` is learned in flight and
        in the tail after the event (none while the valve sits: the seat, not the reference,
        holds it then). ``delay``: the samples by which the loop is later than designed; the
        lead of the update grows by as much (so does T's lag)."""
        self.delay = delay
        in_flight = not (rest or seated)
        e = self.target(rest, x_ref, v_ref) - x_v if in_flight or rest else 0.0
        u = self.step(rest, x_ref, v_ref, e, in_flight)
        c = self.u_seen if seated and not rest else 0.0
        self.charge_lift = self.charge * c if c > 0.0 else 0.0
        return u

    def target(self, rest: bool, x_ref: float, v_ref: float) -> float:
        """The lift the error of this sample is measured from [m] (:class:`LandingTarget`)."""
        T = self.landing
        M = T.margin
        if rest:
            x = M - T.step * (self.tail + 1)
            return x if x > 0.0 else 0.0
        if M > 0.0 and v_ref < 0.0 and x_ref < T.height:
            return x_ref + M - M / T.height * x_ref
        return x_ref

    def step(self, rest: bool, x_ref: float, v_ref: float, error: float, apply: bool) -> float:
        """One sample: whether the reference rests, the reference and its velocity, the error
        measured at this sample against the target [m], whether the correction acts now (the
        valve in flight). Returns the correction of this sample [m] (L2), 0 unless ``apply``.

        The reference's rest ends the event; its error is then recorded for ``lead`` more
        samples, and the update (L3) runs.
        """
        self.u_seen = 0.0
        if rest:
            if self.active:
                if self.tail < self.lead + self.delay and self.n > 0:
                    self.e_now.append(error)
                    self.tail += 1
                else:
                    self._end_event()
            return 0.0
        if self.active and self.tail > 0:
            self._end_event()           # a new event within the tail of the last one
        if not self.active:
            self._start_event()
        if self.n >= self.MAX_SAMPLES:
            return 0.0
        self.e_now.append(error)
        self.x_now.append(x_ref)
        u = self._correction(self._progress(x_ref, v_ref))
        # kept where it cannot act (the valve still seated): the Q-filter then does not pull the
        # correction down towards the lift-off, where it starts to act
        self.u_now.append(u)
        self.u_seen = u
        self.n += 1
        return u if apply else 0.0

    def _progress(self, x: float, v: float) -> float:
        """Where on the last event's grid the reference ``x`` is (L1)."""
        X, n = self.X, self.n
        N = len(X)
        if N < 2:
            return float(n)
        if self.rising and v < 0.0:
            self.rising = False
            if self.cursor < self.peak:
                self.cursor = self.peak
        g = -1.0
        if x < (1.0 - self.PEAK_BAND) * self.lift:
            i = self.cursor
            if self.rising:
                while i + 1 < self.peak and X[i + 1] < x:
                    i += 1
                if i + 1 <= self.peak and X[i] <= x <= X[i + 1] and X[i + 1] > X[i]:
                    g = i + (x - X[i]) / (X[i + 1] - X[i])
            else:
                while i + 1 < N - 1 and X[i + 1] > x:
                    i += 1
                if i + 1 <= N - 1 and X[i] >= x >= X[i + 1] and X[i] > X[i + 1]:
                    g = i + (X[i] - x) / (X[i] - X[i + 1])
            self.cursor = i
        if g >= 0.0:
            if self.n0 < 0:
                self.n0, self.g0 = n, g
            elif n - self.n0 >= 4:
                self.rate = (g - self.g0) / (n - self.n0)
        else:
            g = self.g + self.rate if n > 0 else 0.0
        self.g = g
        return g

    def _correction(self, g: float) -> float:
        """The learned correction at the progress ``g`` (linear between the grid's points; 0 off it)."""
        u = self.u
        N = len(u)
        if N < 2 or g < 0.0 or g > N - 1:
            return 0.0
        i = int(g)
        if i > N - 2:
            i = N - 2
        return u[i] + (g - i) * (u[i + 1] - u[i])

    # -- the update ----------------------------------------------------------------------------
    def _end_event(self):
        """The update (L3) on the event just ended; its reference becomes the index of the next."""
        self.active = False
        e, u_app, X = self.e_now, self.u_now, self.x_now
        N = len(u_app)
        if N < 2 or N >= self.MAX_SAMPLES:
            return
        peak = 0
        for i in range(1, N):
            if X[i] > X[peak]:
                peak = i
        lift = X[peak]
        if self.lift > 0.0 and abs(lift - self.lift) > self.LIFT_TOLERANCE * self.lift:
            # another lift: what was learned was learned on another event
            self.u, self.X, self.peak, self.lift, self.events = [], X, peak, lift, 0
            return
        m, gamma, keep, lim = self.lead + self.delay, self.gain, self.keep, self.limit
        Ne = len(e)
        last = e[Ne - 1]
        v = [keep * u_app[i] + gamma * (e[i + m] if i + m < Ne else last) for i in range(N)]
        u = zero_phase_lowpass(v, self.a)
        self.u = [lim if x > lim else (-lim if x < -lim else x) for x in u]
        self.X, self.peak, self.lift = X, peak, lift
        self.events += 1
