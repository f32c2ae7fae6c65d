"""Stepping and initialization order of a co-simulation from the FMUs' declared dependencies.

An FMU whose output depends directly on an input (``ModelStructure/Outputs`` ``dependencies``
while stepping, ``InitialUnknowns`` at initialization) must come after the FMU feeding that
input. Among FMUs without such a constraint the order of the system file is kept. A cycle of
direct dependencies between variables is an algebraic loop: reported with the FMUs and the
variables on it. ``slaves`` are objects with ``name``, ``inputs``, ``out_deps`` and ``init_deps``;
``connections`` are ``(src, out, dst, inp)`` tuples.
"""

from __future__ import annotations

import collections
import logging

from camless_fmu.cosim.result import AlgebraicLoopError, MasterError

__all__ = ["dependency_edges", "variable_loop", "topological_order", "gauss_seidel_order"]

log = logging.getLogger("camless_fmu.cosim.master")


def dependency_edges(slaves, connections, kind):
    """Component-level direct-dependency edges src -> dst with one variable path each."""
    by_name = {s.name: s for s in slaves}
    edges = collections.defaultdict(list)
    for src, out, dst, inp in connections:
        d = by_name[dst]
        deps = d.out_deps if kind == "step" else d.init_deps
        for o, di in deps.items():
            if di is None or inp in di:
                edges[(src, dst)].append(f"{src}.{out} -> {dst}.{inp} -> {dst}.{o}")
                break
    return edges

def variable_loop(slaves, connections, kind):
    """A cycle of direct dependencies between variables, as a list of 'comp.var', or None."""
    succ = collections.defaultdict(list)
    for src, out, dst, inp in connections:
        succ[(src, out)].append((dst, inp))
    for sl in slaves:
        deps = sl.out_deps if kind == "step" else sl.init_deps
        for o, di in deps.items():
            for i in (sl.inputs if di is None else di):
                succ[(sl.name, i)].append((sl.name, o))
    colour, stack = {}, []

    def visit(n):
        colour[n] = 1
        stack.append(n)
        for m in succ[n]:
            if colour.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if colour.get(m) is None:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        colour[n] = 2
        return None

    for n in list(succ):
        if colour.get(n) is None:
            found = visit(n)
            if found:
                return [f"{c}.{v}" for c, v in found]
    return None

def topological_order(slaves, connections, kind):
    """Component order respecting direct dependencies; an algebraic loop is an error.

    A cycle between components that is not a cycle between variables (A.y1 -> B.u -> B.y2
    -> A.v with A.y1 not depending on A.v) is not a loop: the order then follows the system
    file there, and initialization repeats its propagation until the values settle.
    """
    loop = variable_loop(slaves, connections, kind)
    if loop:
        raise AlgebraicLoopError(
            f"algebraic loop ({'stepping' if kind == 'step' else 'initialization'}) through "
            f"{', '.join(sorted({v.split('.')[0] for v in loop}))}: " + " -> ".join(loop))
    edges = dependency_edges(slaves, connections, kind)
    names = [s.name for s in slaves]
    succ = collections.defaultdict(set)
    indeg = {n: 0 for n in names}
    for a, b in edges:
        if a != b and b not in succ[a]:
            succ[a].add(b)
            indeg[b] += 1
    out, left = [], list(names)
    while left:
        ready = [n for n in left if indeg[n] == 0] or [left[0]]
        n = ready[0]
        left.remove(n)
        out.append(n)
        for m in succ[n]:
            indeg[m] -= 1
    return out

def gauss_seidel_order(slaves, connections, explicit):
    """The Gauss-Seidel order: derived from the stepping dependencies, or ``explicit`` (checked,
    with a warning for each dependency it steps against)."""
    derived = topological_order(slaves, connections, "step")
    if explicit is None:
        return derived
    explicit = list(explicit)
    names = sorted(s.name for s in slaves)
    if sorted(explicit) != names:
        raise MasterError(f"order {explicit} must name every component once: {names}")
    pos = {n: i for i, n in enumerate(explicit)}
    for (a, b), why in dependency_edges(slaves, connections, "step").items():
        if pos[a] > pos[b]:
            log.warning("order %s steps %s before %s although %s", explicit, b, a, why[0])
    return explicit
