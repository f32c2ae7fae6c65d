"""The co-simulated loop linearised as a host steps it: each FMU a sampled linear block, wired in the
host's schedule, and the loop-at-a-time margins of the result.

**Blocks.** Every FMU holds its inputs over a communication step ``h`` and reports its outputs at the
step's end, so each is exactly a discrete block at ``h``::

    x(k+1) = A x(k) + B u(k),      y(k+1) = C x(k+1) + D u(k)

(``D`` for an output that reads a held input, as the stack force ``F_z = K_x (dx_p - x_p)`` does).
The plant blocks are the cores' own linear models, discretised with a zero-order hold:

* piezo (section 1 of docs/model.md) on a band edge (``|V_a| > V_h``, where a stroke moving one
  way keeps it): states ``(V_a, V_z, F_prev)``, the back charge ``D_y (F_z - F_prev) / C_z`` added to
  ``V_z`` at the step's start;
* servo (section 2): ``a_n x'' + b_n x' + c_n x = K_x dx_p + W F_sk``;
* valve (section 3), in flight: ``T_H p' = V_H (K_q (x_sk - x_null) - A_e v) - p``,
  ``T_M v' = V_M (A_AK p - F) - v``, ``x' = v``, the gas force held at the mid-step position
  ``F = F_0 - k_gas (x + h v / 2)`` (``k_gas = F_gas / x_gas`` while it acts); seated, the pressure
  alone; the flow force ``F_sk`` linearised about the servo opening and pressure of the operating
  point.

A controller enters as any block of the same form (:mod:`camless_fmu.analysis.linearise` makes one
of a controller core by numerical linearisation at a recorded state).

**Schedule.** One host step feeds and steps the blocks in a given order: under Gauss-Seidel each
block reads the outputs its sources have at that moment (a source stepped earlier in the step gives
its new output), under Jacobi every block reads the outputs of the step's start. The composed step
is one linear map of the stacked states and outputs. A controller that samples every ``Ts = n h``
is stepped only in the first of ``n`` host steps (it holds its output in the others), and the map
over ``n`` host steps (``lifting``) is a linear time-invariant system at ``Ts``.

**Margins.** The loop is cut at one output: the output is replaced by an injected signal ``w`` (its
readers get ``w`` as they would have got the output: the one of the step before if they read it
before its block steps), and ``z`` is the value the output's block computed. The return ratio ``L(z) = -Z (zI - M)^-1 N`` on the
unit circle gives the gain margin (the smallest ``1/|L|`` where the phase crosses -180 deg), the
phase margin (the smallest angle between ``L`` and -1 where ``|L| = 1``), its crossover, and the delay
margin (the smallest delay that turns a crossover onto -1); the closed loop's stability is that of the
uncut map's eigenvalues.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

__all__ = ["Block", "Loop", "zoh", "piezo_block", "servo_block", "hydraulic_block", "PLANT_LINKS",
           "CONTROL_LINKS", "margins", "dominant_mode"]

#: the plant's internal connections (source, output, destination, input)
PLANT_LINKS = [("piezo", "dx_p", "servo", "dx_p"), ("servo", "F_z", "piezo", "F_z"),
               ("servo", "x_sk", "hydraulic", "x_sk"), ("hydraulic", "F_sk", "servo", "F_sk")]
#: the controller's connections to the plant (its reference inputs are held: they are not in the loop)
CONTROL_LINKS = [("controller", "V_in", "piezo", "V_in"), ("servo", "x_p", "controller", "x_p"),
                 ("servo", "v_p", "controller", "v_p"), ("hydraulic", "x_v", "controller", "x_v"),
                 ("hydraulic", "v_v", "controller", "v_v")]


def zoh(A, B, h: float):
    """``(Phi, Gamma)`` of ``x' = A x + B u`` with ``u`` held over ``h`` (one matrix exponential)."""
    A, B = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(B, float))
    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * h, B * h
    E = expm(M)
    return E[:n, :n], E[:n, n:]


@dataclass
class Block:
    """``x+ = A x + B u``, ``y = C x+ + D u``, with named inputs and outputs; ``sampled`` blocks (the
    controller) step only when the host step holds a sampling instant."""

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: list
    outputs: list
    sampled: bool = False

    def __post_init__(self):
        self.A, self.B = np.atleast_2d(self.A), np.atleast_2d(self.B)
        self.C, self.D = np.atleast_2d(self.C), np.atleast_2d(self.D)
        self.n = self.A.shape[0]


def piezo_block(pz, h: float, region: int = 1) -> Block:
    """The electrical stage on a band edge (``region`` +-1) or inside the band (0)."""
    G = 1.0 / pz.R_a_high + abs(region) / pz.R_a_low
    A = [[-(1.0 / pz.R_0 + G) / pz.C_a, -1.0 / (pz.R_0 * pz.C_a)], [-1.0 / (pz.R_0 * pz.C_z), -1.0 / (pz.R_0 * pz.C_z)]]
    Phi, Gam = zoh(A, [[1.0 / (pz.R_0 * pz.C_a)], [1.0 / (pz.R_0 * pz.C_z)]], h)
    k = pz.D_y / pz.C_z
    J = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -k]])          # (V_a, V_z) after the back charge
    Ju = np.array([[0.0, 0.0], [0.0, k]])
    Ad, Bd = np.zeros((3, 3)), np.zeros((3, 2))
    Ad[:2], Bd[:2] = Phi @ J, Phi @ Ju
    Bd[:2, 0] += Gam[:, 0]
    Bd[2, 1] = 1.0                                           # F_prev+ = F_z
    return Block("piezo", Ad, Bd, [[0.0, pz.D_x, 0.0]], np.zeros((1, 2)), ["V_in", "F_z"], ["dx_p"])


def servo_block(sv, h: float) -> Block:
    Phi, Gam = zoh([[0.0, 1.0], [-sv.c_n / sv.a_n, -sv.b_n / sv.a_n]], [[0.0, 0.0], [sv.K_x / sv.a_n, sv.W / sv.a_n]], h)
    C = [[1.0, 0.0], [0.0, 1.0], [sv.W, 0.0], [-sv.K_x, 0.0]]
    D = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [sv.K_x, 0.0]]
    return Block("servo", Phi, Gam, C, D, ["dx_p", "F_sk"], ["x_p", "v_p", "x_sk", "F_z"])


def hydraulic_block(hy, h: float, k_gas: float = 0.0, x_o: float = 0.0, p0: float = 0.0,
                    seated: bool = False) -> Block:
    """The valve in flight (or seated) about an operating point: gas stiffness ``k_gas`` [N/m], servo
    opening ``x_o = x_sk - x_null`` [m] and pressure ``p0`` [Pa] for the flow force."""
    A_e = hy.A_AK + hy.K2Lidx
    s = 1.0 if x_o >= 0.0 else -1.0
    C = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [hy.K_flow_force * s * x_o, 0.0, 0.0]]
    D = [[0.0], [0.0], [-hy.K_flow_force * (hy.p_S - s * p0)]]
    if seated:
        Phi, Gam = zoh([[-1.0 / hy.T_H]], [[hy.V_H * hy.K_q / hy.T_H]], h)
        Ad, Bd = np.zeros((3, 3)), np.zeros((3, 1))
        Ad[0, 0], Bd[0, 0] = Phi[0, 0], Gam[0, 0]
        return Block("hydraulic", Ad, Bd, C, D, ["x_sk"], ["x_v", "v_v", "F_sk"])
    A = [[-1.0 / hy.T_H, -hy.V_H * A_e / hy.T_H, 0.0], [hy.V_M * hy.A_AK / hy.T_M, -1.0 / hy.T_M, 0.0], [0.0, 1.0, 0.0]]
    Phi, Gam = zoh(A, [[hy.V_H * hy.K_q / hy.T_H, 0.0], [0.0, -hy.V_M / hy.T_M], [0.0, 0.0]], h)
    Ad = Phi + np.outer(Gam[:, 1], [0.0, -k_gas * h / 2.0, -k_gas])
    return Block("hydraulic", Ad, Gam[:, :1], C, D, ["x_sk"], ["x_v", "v_v", "F_sk"])


@dataclass
class Loop:
    """Blocks wired by ``links`` and stepped in ``order`` under ``scheme`` (``"gauss-seidel"`` or
    ``"jacobi"``); a sampled block steps once every ``substeps`` host steps (module docstring)."""

    blocks: list
    links: list
    order: list
    scheme: str
    substeps: int = 1
    _x: dict = field(init=False, default_factory=dict)
    _y: dict = field(init=False, default_factory=dict)

    def __post_init__(self):
        if self.scheme not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"scheme {self.scheme!r} is not 'gauss-seidel' or 'jacobi'")
        self.by_name = {b.name: b for b in self.blocks}
        i = 0
        for b in self.blocks:
            self._x[b.name] = slice(i, i + b.n)
            i += b.n
        for b in self.blocks:
            self._y[b.name] = slice(i, i + len(b.outputs))
            i += len(b.outputs)
        self.N = i

    def output_row(self, block: str, output: str) -> np.ndarray:
        r = np.zeros(self.N)
        r[self._y[block].start + self.by_name[block].outputs.index(output)] = 1.0
        return r

    def _inputs(self, b: Block, cur: dict, start: dict):
        """The rows of ``b``'s inputs in terms of the stacked state (and of ``w``), as the schedule
        feeds them: Jacobi reads the step's start, Gauss-Seidel what is there now."""
        U = np.zeros((len(b.inputs), self.N + 1))
        src = start if self.scheme == "jacobi" else cur
        for s, out, d, inp in self.links:
            if d == b.name:
                U[b.inputs.index(inp)] += src[s][self.by_name[s].outputs.index(out)]
        return U

    def step(self, sample: bool, cut=None):
        """One host step: ``[X+; .] = T [X; w]`` as an (N, N+1) matrix, and the row of the cut
        output as computed (``cut = (block, output)``; its readers get ``w``)."""
        # the cut output's own state holds the w of the step before, which is what a reader gets
        # that steps before the cut block in this step (or under Jacobi); w itself once it has stepped
        E = np.eye(self.N + 1)
        cur = {nm: E[self._y[nm]] for nm in self.by_name}
        start, T, Z = dict(cur), E[:self.N].copy(), np.zeros(self.N + 1)
        for nm in self.order:
            b = self.by_name[nm]
            if b.sampled and not sample:
                continue
            U = self._inputs(b, cur, start)
            xn = b.A @ E[self._x[nm]] + b.B @ U
            yn = b.C @ xn + b.D @ U
            T[self._x[nm]] = xn
            if cut is not None and nm == cut[0]:
                j = b.outputs.index(cut[1])
                Z, yn = yn[j].copy(), yn.copy()
                yn[j] = E[self.N]
            cur = dict(cur, **{nm: yn})
        for nm in self.by_name:
            T[self._y[nm]] = cur[nm]
        return T, Z

    def lifted(self, cut=None):
        """The map over one sampling period (``substeps`` host steps): ``(M, N, Z)``, ``X+ = M X + N w``,
        ``z = Z X``."""
        T, Z = self.step(True, cut)
        for _ in range(self.substeps - 1):
            T2, _ = self.step(False, cut)
            T = T2 @ np.vstack([T, np.eye(self.N + 1)[self.N]])
        return T[:, :self.N], T[:, self.N], Z[:self.N]

    def closed(self) -> np.ndarray:
        """The closed loop's map over one sampling period (nothing cut)."""
        return self.lifted(None)[0]


def margins(M, N, Z, Ts: float, w_min: float = 30.0, points: int = 900) -> dict:
    """Loop-at-a-time margins of ``L(z) = -Z (zI - M)^-1 N``, ``z = exp(j w Ts)`` on a log grid from
    ``w_min`` [rad/s] to the Nyquist frequency, for a loop that is stable closed (multiple crossovers
    and a conditionally stable loop included):

    * ``gm`` [dB]: the smallest gain increase that makes ``L`` pass through -1 (at the phase
      crossovers where ``|L| < 1``); ``gm_down`` [dB]: the smallest decrease (where ``|L| > 1``);
    * ``pm`` [deg]: the smallest angle between ``L`` and -1 at a gain crossover, ``wc`` [rad/s] there;
    * ``dm`` [s]: the smallest pure delay that makes ``L`` pass through -1 (the lag to -180 deg at a
      gain crossover, over its frequency);
    * ``smax``: the peak of the sensitivity ``1/|1 + L|``.
    """
    w = np.logspace(math.log10(w_min), math.log10(math.pi / Ts * 0.999), points)
    zs = np.exp(1j * w * Ts)
    n = M.shape[0]
    X = np.linalg.solve(zs[:, None, None] * np.eye(n)[None] - M[None], np.broadcast_to(N[:, None], (len(w), n, 1)))
    L = -(X[:, :, 0] @ Z)
    mag, ph = np.abs(L), np.degrees(np.unwrap(np.angle(L)))
    out = dict(gm=math.inf, gm_down=math.inf, pm=math.inf, wc=math.nan, dm=math.inf,
               smax=float(np.max(1.0 / np.abs(1.0 + L))))
    for i in range(len(w) - 1):
        if (mag[i] - 1.0) * (mag[i + 1] - 1.0) < 0.0:
            f = (1.0 - mag[i]) / (mag[i + 1] - mag[i])
            wi, lag = w[i] + f * (w[i + 1] - w[i]), (ph[i] + f * (ph[i + 1] - ph[i]) + 180.0) % 360.0
            if min(lag, 360.0 - lag) < out["pm"]:
                out["pm"], out["wc"] = min(lag, 360.0 - lag), wi
            out["dm"] = min(out["dm"], math.radians(lag) / wi)
        if math.floor((ph[i] + 180.0) / 360.0) != math.floor((ph[i + 1] + 180.0) / 360.0):
            m = 0.5 * (mag[i] + mag[i + 1])
            key = "gm" if m < 1.0 else "gm_down"
            out[key] = min(out[key], abs(20.0 * math.log10(m)))
    return out


def dominant_mode(M, Ts: float, w_lo: float = 1e3):
    """The least damped closed-loop mode above ``w_lo`` [rad/s]: ``(w [rad/s], zeta, |z|)``, from the
    eigenvalues ``z`` of the map over a sampling period (``s = ln z / Ts``)."""
    best = None
    for z in np.linalg.eigvals(M):
        if abs(z) < 1e-9 or z.imag <= 0.0:
            continue
        s = np.log(z) / Ts
        wn = abs(s)
        if wn > w_lo:
            zeta = -s.real / wn
            if best is None or zeta < best[1]:
                best = (float(wn), float(zeta), float(abs(z)))
    return best
