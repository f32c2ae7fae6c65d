"""The master on small Python stand-ins: Jacobi delay, Gauss-Seidel order, loops, status."""

import numpy as np
import pytest

from camless_fmu.cosim.master import AlgebraicLoopError, CoSimulationError, Master, MasterError
from standins import PythonSlave


class Source(PythonSlave):
    """y(t) = t (a ramp), computed in doStep for t + h."""
    outputs = {"y": "m"}

    def step(self, t, h, u):
        return {"y": t + h}


class Delay(PythonSlave):
    """Moore: y(t_{k+1}) = u held over the step (no direct feedthrough)."""
    inputs = {"u": "m"}
    outputs = {"y": "m"}
    out_deps = {"y": []}
    init_deps = {"y": []}

    def step(self, t, h, u):
        return {"y": u["u"]}


class Gain(PythonSlave):
    """Mealy: y = 2 u, directly (declared feedthrough)."""
    inputs = {"u": "m"}
    outputs = {"y": "m"}
    out_deps = {"y": ["u"]}
    init_deps = {"y": ["u"]}

    def outputs_now(self, u):
        return {"y": 2.0 * u["u"]}

    def step(self, t, h, u):
        return {"y": 2.0 * u["u"]}


class Failing(PythonSlave):
    inputs = {"u": "m"}
    outputs = {"y": "m"}
    out_deps = {"y": []}

    def step(self, t, h, u):
        if t >= 3 * 0.1 - 1e-12:
            raise ValueError(f"input u = {u['u']} too large")
        return {"y": u["u"]}


def chain(cls_list, scheme, order=None, h=0.1):
    slaves = [c(f"s{i}") for i, c in enumerate(cls_list)]
    conns = [(f"s{i}", "y", f"s{i + 1}", "u") for i in range(len(slaves) - 1)]
    return Master(slaves, conns, step=h, scheme=scheme, order=order)


def test_jacobi_delays_each_connection_by_one_step():
    m = chain([Source, Delay, Delay], "jacobi")
    r = m.run(1.0, record=["s0.y", "s1.y", "s2.y"])
    t = r.time
    np.testing.assert_allclose(r["s0.y"], t)
    # s1 steps [t_k, t_k+h] with s0's output at t_k, so each connection adds one step of delay
    np.testing.assert_allclose(r["s1.y"][1:], t[1:] - 0.1, atol=1e-12)
    np.testing.assert_allclose(r["s2.y"][2:], t[2:] - 0.2, atol=1e-12)


def test_gauss_seidel_passes_the_newest_values():
    m = chain([Source, Delay, Delay], "gauss-seidel")
    assert m.order == ["s0", "s1", "s2"]
    r = m.run(1.0, record=["s0.y", "s1.y", "s2.y"])
    np.testing.assert_allclose(r["s1.y"][1:], r.time[1:], atol=1e-12)
    np.testing.assert_allclose(r["s2.y"][1:], r.time[1:], atol=1e-12)


def test_time_comes_from_an_integer_counter():
    seen = []

    class Clock(PythonSlave):
        outputs = {"y": "s"}

        def step(self, t, h, u):
            seen.append(t)
            return {"y": t}

    Master([Clock("c")], [], step=0.1).run(100.0)
    assert seen[-1] == 999 * 0.1          # not a sum of 999 rounded 0.1s


def test_gauss_seidel_order_follows_direct_feedthrough():
    # listed gain-before-source, but the gain's output depends on its input: source first
    slaves = [Gain("g"), Delay("d"), Source("src")]
    conns = [("src", "y", "g", "u"), ("g", "y", "d", "u")]
    m = Master(slaves, conns, step=0.1, scheme="gauss-seidel")
    assert m.order.index("src") < m.order.index("g")
    r = m.run(0.5, record=["g.y", "d.y"])
    np.testing.assert_allclose(r["g.y"][1:], 2 * r.time[1:], atol=1e-12)


def test_explicit_order_overrides_the_derived_one():
    m = chain([Source, Delay, Delay], "gauss-seidel", order=["s2", "s1", "s0"])
    assert m.order == ["s2", "s1", "s0"]
    r = m.run(1.0, record=["s2.y"])
    # reversed order: every FMU sees its feeder's older value, the delays of Jacobi
    np.testing.assert_allclose(r["s2.y"][2:], r.time[2:] - 0.2, atol=1e-12)
    with pytest.raises(MasterError, match="every component once"):
        chain([Source, Delay], "gauss-seidel", order=["s0"])


def test_algebraic_loop_is_detected_with_fmus_and_variables():
    slaves = [Gain("a"), Gain("b")]
    conns = [("a", "y", "b", "u"), ("b", "y", "a", "u")]
    with pytest.raises(AlgebraicLoopError) as e:
        Master(slaves, conns, step=0.1)
    msg = str(e.value)
    assert "a.y" in msg and "b.u" in msg and "b.y" in msg and "a.u" in msg


def test_loop_through_a_delay_is_not_algebraic():
    slaves = [Gain("a"), Delay("b")]
    conns = [("a", "y", "b", "u"), ("b", "y", "a", "u")]
    m = Master(slaves, conns, step=0.1)
    assert m.order == ["b", "a"]


def test_initialization_propagates_start_values_through_feedthrough():
    class Const(PythonSlave):
        outputs = {"y": "m"}
        start = {"y": 3.0}

        def step(self, t, h, u):
            return {"y": 3.0}

    slaves = [Gain("g2"), Gain("g1"), Const("c")]
    conns = [("c", "y", "g1", "u"), ("g1", "y", "g2", "u")]
    r = Master(slaves, conns, step=0.1).run(0.2, record=["g1.y", "g2.y"])
    assert r["g1.y"][0] == 6.0 and r["g2.y"][0] == 12.0


def test_failure_names_component_time_and_message_and_keeps_results():
    m = chain([Source, Failing], "gauss-seidel")
    with pytest.raises(CoSimulationError) as e:
        m.run(1.0, record=["s0.y", "s1.y"])
    err = e.value
    assert err.component == "s1" and err.time == pytest.approx(0.3) and err.status == "error"
    assert "too large" in str(err)
    assert err.result.status == "failed"
    assert len(err.result.time) == 4             # t = 0, 0.1, 0.2, 0.3 were computed
    np.testing.assert_allclose(err.result["s1.y"], [0.0, 0.1, 0.2, 0.3])


@pytest.mark.parametrize("conns,msg", [
    ([("s0", "nope", "s1", "u")], "has no output 'nope'"),
    ([("s0", "y", "s1", "nope")], "has no input 'nope'"),
    ([("s0", "y", "zz", "u")], "no component 'zz'"),
    ([("s0", "y", "s1", "u"), ("s0", "y", "s1", "u")], "fed twice"),
])
def test_bad_connections(conns, msg):
    with pytest.raises(MasterError, match=msg):
        Master([Source("s0"), Delay("s1")], conns, step=0.1)


def test_unit_mismatch():
    class Volts(PythonSlave):
        inputs = {"u": "V"}
        outputs = {}

    with pytest.raises(MasterError, match="unit mismatch"):
        Master([Source("s0"), Volts("s1")], [("s0", "y", "s1", "u")], step=0.1)


def test_bad_step_and_stop():
    with pytest.raises(MasterError, match="positive"):
        Master([Source("s")], [], step=0.0)
    with pytest.raises(MasterError, match="whole number"):
        Master([Source("s")], [], step=0.1).run(0.25)


class StatusSlave(PythonSlave):
    """Returns the status ``code`` from fmi2DoStep at t = 0.2 s."""
    inputs = {"u": "m"}
    outputs = {"y": "m"}
    out_deps = {"y": []}
    code = 0

    def do_step(self, t, h):
        if abs(t - 0.2) < 1e-9:
            self._messages.append(("x", f"status {self.code} at t = {t}"))
            return self.code
        return super().do_step(t, h)


@pytest.mark.parametrize("code,label", [(1, "warning"), (2, "discard"), (3, "error"), (4, "fatal")])
def test_fmu_status_per_the_standard(code, label, caplog):
    cls = type("S", (StatusSlave,), {"code": code})
    terminated = []
    cls.terminate = lambda self: terminated.append(self.name)
    m = Master([Source("src"), cls("s")], [("src", "y", "s", "u")], step=0.1)
    if code == 1:
        with caplog.at_level("WARNING", logger="camless_fmu.cosim.master"):
            r = m.run(0.5, record=["s.y"])
        assert r.status == "complete" and len(r.time) == 6          # a warning is logged, the run goes on
        assert any("warning" in rec.message and "s" in rec.message for rec in caplog.records)
        return
    with pytest.raises(CoSimulationError) as e:
        m.run(0.5, record=["s.y"])
    err = e.value
    assert err.status == label and err.component == "s" and err.time == pytest.approx(0.2)
    assert f"status {code} at t = 0.2" in str(err) and len(err.result.time) == 3
    assert terminated == ["src"] or "s" not in terminated             # the failing FMU is not terminated
