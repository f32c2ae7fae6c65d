"""The FMI 2.0 callback functions of this process: created once, routed per instance.

An FMU keeps the logger and the memory functions it was instantiated with and may call them
until ``fmi2FreeInstance`` returns (pythonfmu's instance frees its memory through them then).
fmpy's logger proxy (``fmpy.logging.addLoggerProxy``), which formats an FMU's variadic message
before Python sees it, holds *one* Python logger per process (a C static): the logger registered
last receives the messages of every instance in the process, whoever instantiated it.

So the process has one logger, one allocator and one release function (ctypes thunks made on
first use and never freed: a constant, not a cost per run), and every instance a small struct of
its own, copied by the FMU at ``fmi2Instantiate``, whose ``componentEnvironment`` is a key into a
table of where that instance's messages go (its slave's message list). The key is dropped when
the instance is freed. Nothing of a run (its master, its slaves) stays alive because of a
callback, and an FMU that logs at any time calls a valid function: a message of an instance no
longer in the table (or of one instantiated with fmpy's default callbacks, which the proxy also
routes here) goes to this module's logger only.
"""

from __future__ import annotations

import ctypes
import itertools
import logging

from camless_fmu.cosim.result import STATUS

__all__ = ["instance_callbacks", "release", "routed"]

log = logging.getLogger("camless_fmu.cosim.callbacks")

_ROUTES: dict[int, tuple] = {}        # key -> (instance name, the message list it appends to)
_KEYS = itertools.count(1)            # 0 would reach the logger as None
_FUNCTIONS = None                     # (logger, allocate, free) thunks of this process


def _logger(env, instance, status, category, message):
    name = instance.decode("utf-8", "replace") if instance else "?"
    text = message.decode("utf-8", "replace") if message else ""
    label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
    route = _ROUTES.get(env) if env else None
    if route is not None:
        route[1].append((label, text))
    if status >= 1:
        log.warning("[%s] %s: %s", label, name, text)
    else:
        log.debug("[%s] %s: %s", label, name, text)


def _functions():
    global _FUNCTIONS
    if _FUNCTIONS is None:
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackLoggerTYPE)

        _FUNCTIONS = (fmi2CallbackLoggerTYPE(_logger), fmi2CallbackAllocateMemoryTYPE(calloc),
                      fmi2CallbackFreeMemoryTYPE(free))
    return _FUNCTIONS


def instance_callbacks(name: str, messages) -> tuple:
    """``(fmi2CallbackFunctions, key)`` for one instance: its messages are appended to
    ``messages`` (as ``(status label, text)``) until :func:`release` of ``key``."""
    from fmpy.fmi2 import fmi2CallbackFunctions

    logger, allocate, free = _functions()
    key = next(_KEYS)
    cb = fmi2CallbackFunctions()
    cb.logger, cb.allocateMemory, cb.freeMemory = logger, allocate, free
    cb.componentEnvironment = key
    try:
        from fmpy.logging import addLoggerProxy

        # the proxy's one Python logger becomes this process's (again, if another was registered)
        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # noqa: BLE001 - without the proxy, messages arrive unformatted
        pass
    _ROUTES[key] = (name, messages)
    return cb, key


def release(key) -> None:
    """Stop routing the messages of an instance (call it once the instance is freed)."""
    _ROUTES.pop(key, None)


def routed() -> int:
    """How many instances have their messages routed now (each one not yet freed)."""
    return len(_ROUTES)
