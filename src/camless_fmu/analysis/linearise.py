"""A controller core linearised at a recorded state: the sampled block of its law about one operating point.

A controller's sample is a map ``(s, u) -> (s+, V_in)`` of its state ``s`` (what ``get_state``
returns: numbers, lists and nested records) and its inputs ``u``. About a state recorded in a run, with
every discrete part of it held (the event's phase, the hysteresis branch, the host's loop delay the
controller has found; counters advance as they do), the map is smooth, and its Jacobians by central differences,

    A = ds+/ds,   B = ds+/du,   V_in+ = C s+

are the controller as a block of :class:`camless_fmu.analysis.linear_loop.Block` (``sampled``: it
steps at its sampling instants only). The state's real numbers are the block's states; integers,
Booleans and ``None`` are the held discrete parts. Each number is perturbed by
``1e-6 |s_i| + floor`` (``floor`` a small absolute step for states at zero), small enough that no
branch of the law changes (the operating points are chosen away from switching instants: a perturbed sample whose discrete
parts end otherwise than the unperturbed one's is an error).
"""

from __future__ import annotations

import copy

import numpy as np

from camless_fmu.analysis.linear_loop import Block

__all__ = ["flatten", "rebuild", "linearise_controller"]

#: the controller's inputs, in the order of ``sample``
INPUTS = ("x_v_ref", "v_v_ref", "a_v_ref", "x_v", "v_v", "x_p", "v_p")


def _leaves(obj, path=()):
    """``(path, value)`` of every real number in a nested record (bools and ints are not reals)."""
    if isinstance(obj, dict):
        for k in sorted(obj):
            yield from _leaves(obj[k], path + (k,))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _leaves(v, path + (i,))
    elif isinstance(obj, float):
        yield path, obj


def flatten(state) -> tuple[np.ndarray, list]:
    """The real numbers of ``state`` as a vector, and their paths."""
    leaves = list(_leaves(state))
    return np.array([v for _, v in leaves], dtype=float), [p for p, _ in leaves]


def _discrete(obj):
    """The held parts of a state: its structure with every real number blanked."""
    if isinstance(obj, dict):
        return {k: _discrete(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_discrete(v) for v in obj)
    return None if isinstance(obj, float) else obj


def rebuild(state, paths, x):
    """A copy of ``state`` with the real numbers at ``paths`` set to ``x``."""
    out = copy.deepcopy(state)
    for p, v in zip(paths, x):
        node = out
        for k in p[:-1]:
            node = node[k]
        if isinstance(node, tuple):
            raise TypeError(f"state entry {p} sits in a tuple, which cannot be set")
        node[p[-1]] = float(v)
    return out


def _listify(obj):
    """Tuples as lists, so that every real number of a state can be set in place."""
    if isinstance(obj, dict):
        return {k: _listify(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_listify(v) for v in obj]
    return obj


def _one_sample(ctrl, state, u):
    ctrl.set_state(copy.deepcopy(state))
    V = ctrl.sample(*u)
    s1 = _listify(ctrl.get_state())
    return s1, V


def linearise_controller(ctrl, u0, floor: float = 1e-12, name: str = "controller",
                         held_inputs=("x_v_ref", "v_v_ref", "a_v_ref")) -> Block:
    """The controller ``ctrl`` (any core with ``get_state``, ``set_state`` and ``sample`` of the seven
    inputs of :data:`INPUTS`) linearised at its present state and the inputs ``u0``; the controller is
    left in the state it had. The inputs ``held_inputs`` (the reference, which is not in the loop)
    get zero columns."""
    s0 = _listify(ctrl.get_state())
    x0, paths = flatten(s0)
    base, _ = _one_sample(ctrl, s0, u0)
    xb, paths_b = flatten(base)
    if paths_b != paths:
        raise ValueError("the controller's state changes its shape in this sample (a history still filling, "
                         "a record set or cleared): choose another operating point")
    n, m = len(x0), len(u0)
    A, B = np.zeros((n, n)), np.zeros((n, m))
    held = _discrete(base)
    for i in range(n):
        A[:, i] = _column(ctrl, s0, paths, x0, u0, i, floor, held, state=True)
    for j in range(m):
        if INPUTS[j] not in held_inputs:
            B[:, j] = _column(ctrl, s0, paths, x0, u0, j, floor, held, state=False)
    C = np.zeros((1, n))
    C[0, paths.index(("V_in",))] = 1.0
    ctrl.set_state(copy.deepcopy(s0))
    return Block(name, A, B, C, np.zeros((1, m)), list(INPUTS), ["V_in"], sampled=True)


def _column(ctrl, s0, paths, x0, u0, i, floor, held, state: bool):
    """One column of the Jacobian by central differences (a state's or an input's)."""
    v = x0[i] if state else u0[i]
    eps = 1e-6 * abs(v) + floor
    cols = []
    for sign in (1.0, -1.0):
        if state:
            x = x0.copy()
            x[i] += sign * eps
            s, u = rebuild(s0, paths, x), u0
        else:
            s, u = s0, list(u0)
            u[i] += sign * eps
        s1, _ = _one_sample(ctrl, s, u)
        if _discrete(s1) != held:
            raise ValueError(f"a branch of the law changes under a perturbation of {paths[i] if state else INPUTS[i]}")
        cols.append(flatten(s1)[0])
    return (cols[0] - cols[1]) / (2.0 * eps)
