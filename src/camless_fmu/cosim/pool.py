"""FMU instances kept across runs: what a sweep worker steps point after point.

Loading an FMU and instantiating it costs more than stepping it through an engine cycle
(pythonfmu runs the FMU's script again and builds its Python slave; fmpy loads the library and
binds its functions; the model description is read and validated). A :class:`SlavePool` keeps one
:class:`~camless_fmu.cosim.slaves.FmuSlave` per component and FMU file, made with ``reuse=True``:
the master's ``instantiate`` then calls ``fmi2Reset`` and ``fmi2SetupExperiment`` on the instance
of the last run, the parameters of the new run are set and the FMU is initialised again, as a new
instance would be. (pythonfmu's ``fmi2Reset`` builds the FMU's Python slave anew from its class:
nothing of the last run survives it.) An instance that failed fatally, or that does not accept the
reset, is freed and replaced by a new one, so a failed run does not reach into the next.

The instances' logger is this process's one (:mod:`camless_fmu.cosim.callbacks`), valid for as
long as any instance lives; :meth:`SlavePool.close` frees them all.

    pool = SlavePool()
    with pool.borrow(system) as slaves:
        result = Master.from_system(system, slaves=slaves).run(stop)
"""

from __future__ import annotations

import contextlib
import os
import threading
from pathlib import Path

from camless_fmu.cosim.slaves import FmuSlave

__all__ = ["SlavePool", "process_pool"]

_PROCESS_POOL = None


class SlavePool:
    """Slaves kept with their instances between runs, one per (component, FMU file)."""

    def __init__(self):
        self._idle: dict[tuple, list] = {}
        self._lock = threading.Lock()

    @staticmethod
    def _key(name: str, source) -> tuple:
        # the file's identity as well as its path: an FMU rebuilt in place is loaded anew
        st = os.stat(source)
        return name, str(Path(source).resolve()), st.st_mtime_ns, st.st_size

    def take(self, system) -> list:
        """A slave for every component of ``system`` (``.components``, each with ``.name`` and
        ``.source``), kept ones first; give them back with :meth:`give_back`."""
        out = []
        for c in system.components:
            try:
                key = self._key(c.name, c.source)
            except OSError:         # no such file: the slave says so, as it would outside a pool
                out.append(FmuSlave(c.name, c.source))
                continue
            with self._lock:
                idle = self._idle.get(key)
                slave = idle.pop() if idle else None
            if slave is None:
                slave = FmuSlave(c.name, c.source, reuse=True)
                slave._pool_key = key
            out.append(slave)
        return out

    def give_back(self, slaves) -> None:
        """Keep these slaves (and their instances) for the next run."""
        with self._lock:
            for s in slaves:
                key = getattr(s, "_pool_key", None)
                if key is not None:
                    self._idle.setdefault(key, []).append(s)

    @contextlib.contextmanager
    def borrow(self, system):
        """:meth:`take`, then :meth:`give_back` whatever the run did."""
        slaves = self.take(system)
        try:
            yield slaves
        finally:
            self.give_back(slaves)

    def instances(self) -> int:
        """How many kept slaves hold a live instance."""
        with self._lock:
            return sum(s.instantiated for idle in self._idle.values() for s in idle)

    def close(self) -> None:
        """Free every kept instance and forget the slaves."""
        with self._lock:
            idle, self._idle = self._idle, {}
        for slaves in idle.values():
            for s in slaves:
                try:
                    s.close()
                except Exception:  # noqa: BLE001 - freeing one must not keep the others alive
                    pass


def process_pool() -> SlavePool:
    """This process's pool (made on first use; its instances are freed at exit, before the
    interpreter finalizes)."""
    global _PROCESS_POOL
    if _PROCESS_POOL is None:
        import atexit

        _PROCESS_POOL = SlavePool()
        atexit.register(_PROCESS_POOL.close)
    return _PROCESS_POOL
