"""A third-party pythonfmu FMU with the contract's ports but no units (pythonfmu 0.7 cannot
declare them) and no time stamps swaps in for the lift profile."""

import textwrap

import numpy as np
import pytest

from camless_fmu.studies.runner import run_scenario
from camless_fmu.studies.scenario import scenario_from_dict

PROFILE = textwrap.dedent('''
    import math
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real


    class ThirdPartyLift(Fmi2Slave):
        """A cosine bump of 8 mm over 260 crank degrees from 130 degrees at 8000 rpm."""

        author = "someone else"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.x_v_ref = self.v_v_ref = self.a_v_ref = 0.0
            for name in ("x_v_ref", "v_v_ref", "a_v_ref"):
                self.register_variable(Real(name, causality=Fmi2Causality.output))

        def do_step(self, t, h):
            w = 6.0 * 8000.0
            t0, T = 130.0 / w, 260.0 / w
            s = (t + h - t0) / T
            if 0.0 < s < 1.0:
                k = 2.0 * math.pi / T
                self.x_v_ref = 4e-3 * (1.0 - math.cos(2.0 * math.pi * s))
                self.v_v_ref = 4e-3 * k * math.sin(2.0 * math.pi * s)
                self.a_v_ref = 4e-3 * k * k * math.cos(2.0 * math.pi * s)
            else:
                self.x_v_ref = self.v_v_ref = self.a_v_ref = 0.0
            return True
''')


def test_unitless_third_party_profile_swaps_in_and_runs(fmu_dir, tmp_path, caplog):
    from pythonfmu import FmuBuilder

    script = tmp_path / "ThirdPartyLift.py"
    script.write_text(PROFILE)
    fmu = FmuBuilder.build_FMU(script, dest=tmp_path)
    sc = scenario_from_dict({"name": "third-party", "stop_time": 0.015, "replace": {"lift": str(fmu)}},
                            path=tmp_path / "s.toml")
    with caplog.at_level("WARNING"):
        out = run_scenario(sc, fmu_dir=fmu_dir, write=False)
    text = caplog.text
    assert "no unit" in text and "lift.x_v_ref" in text            # the warning names both ends
    m = out.metrics
    assert out.result.status == "complete"
    assert m["max_position_error_rel"] < 0.02                      # tracked, not only run
    assert m["landed"] and m["seating_velocity"] < 0.2
    assert np.max(out.result["lift.x_v_ref"]) == pytest.approx(8e-3, rel=1e-3)
