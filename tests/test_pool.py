"""What a finished run leaves behind: nothing of its master, its slaves or their callbacks; and
each FMU instance's messages reach its own slave."""

import gc
import weakref

from camless_fmu.cosim import callbacks
from camless_fmu.cosim.master import Master
from camless_fmu.cosim.system import default_system


def test_a_finished_master_and_its_slaves_are_released(fmu_dir):
    """No reference to a master, its slaves or its callbacks outlives its run (each run used to
    stay alive through the callbacks it instantiated its FMUs with)."""
    routed = callbacks.routed()
    master = Master.from_system(default_system(fmu_dir))
    master.run(10 * 20e-6, record=["hydraulic.x_v"])
    refs = [weakref.ref(master)] + [weakref.ref(s) for s in master.slaves]
    del master
    gc.collect()
    assert [r() for r in refs] == [None] * len(refs)
    assert callbacks.routed() == routed            # every instance freed, its messages no longer routed


def test_each_instance_gets_its_own_messages(fmu_dir):
    """Two live instances of one FMU under the same name (two masters' ``servo``): the message of
    the one that fails reaches its own slave only."""
    from camless_fmu.cosim.slaves import FmuSlave

    good, bad = (FmuSlave("servo", fmu_dir / "MechanicalServoValve.fmu") for _ in range(2))
    for s, params in ((good, {}), (bad, {"W": -1.0})):
        s.instantiate(0.0, 1.0)
        s.set_parameters(params)
        s.enter_init()
        s.exit_init()
        s.bind([], [])
    try:
        assert bad.do_step(0.0, 20e-6) == 2 and good.do_step(0.0, 20e-6) == 0
        assert any("W" in text for _, text in bad.messages())
        assert good.messages() == []
    finally:
        for s in (good, bad):
            s.terminate()
            s.free()
