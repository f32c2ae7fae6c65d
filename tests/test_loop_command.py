"""``camless-fmu loop``: the project's own host of the twelve physical connections
(``studies.cycles``). What it prints is what :func:`run_cycles` computes, each value a user gives
is checked before anything runs, and the named orders are defined once."""

import json

import pytest

from camless_fmu.cli import main
from camless_fmu.studies import cycles
from camless_fmu.studies.checks import InputError


def _table_rows(text: str) -> list:
    """The cycle rows of the printed table: (cycle, rpm, error [%], landing [m/s] or None)."""
    rows = []
    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0].isdigit():
            land = None if parts[3] == "not" else float(parts[3])
            rows.append((int(parts[0]), float(parts[1]), float(parts[2]), land))
    return rows


def test_the_command_prints_and_writes_what_the_host_computes(tmp_path, capsys):
    """One cycle under Jacobi, a plant change and a speed given by the user: the table and the
    JSON carry the figures of run_cycles with the same values, to the printed digits and to the
    bit."""
    out = tmp_path / "loop.json"
    code = main(["loop", "--cycles", "1", "--scheme", "jacobi", "--rpm", "7000",
                 "--set", "hydraulic.C_d=0.6", "--json", str(out)])
    assert code == 0
    rows = _table_rows(capsys.readouterr().out)
    ref = cycles.run_cycles(1, "jacobi", cycles.ORDERS["controller first"],
                            {"hydraulic": {"C_d": 0.6}}, [7000.0])["cycles"][0]
    assert rows == [(1, 7000.0, round(100 * ref["error"], 3),
                     None if ref["landing"] is None else round(ref["landing"], 3))]
    written = json.loads(out.read_text())
    assert written["scheme"] == "jacobi"
    assert written["parameters"] == {"hydraulic": {"C_d": 0.6}}
    assert written["cycles"][0]["error"] == ref["error"]
    assert written["cycles"][0]["landing"] == ref["landing"]
    assert written["cycles"][0]["rpm"] == 7000.0


def test_a_named_order_and_the_same_order_spelled_out_are_one_run():
    named = cycles.run_loop("1", order="plant first")
    spelled = cycles.run_loop("1", order=",".join(cycles.ORDERS["plant first"]))
    assert named["order"] == spelled["order"] == cycles.ORDERS["plant first"]
    assert named["cycles"][0]["error"] == spelled["cycles"][0]["error"]


def test_the_orders_report_uses_the_hosts_orders():
    from camless_fmu.analysis import schedules_report

    assert schedules_report.ORDERS is cycles.ORDERS


@pytest.mark.parametrize("args, names", [
    (["--order", "controller,piezo,servo,lift"], "--order 'controller,piezo,servo,lift': a named order"),
    (["--order", "sideways"], "--order 'sideways': a named order"),
    (["--rpm", "-5"], "lift.rpm"),
    (["--rpm", "8000,fast"], "--rpm '8000,fast': expected a speed"),
    (["--rpm", "8000,7000,6000", "--cycles", "2"], "3 speeds for 2 cycles"),
    (["--cycles", "1.5"], "--cycles 1.5: the loop runs whole engine cycles"),
    (["--cycles", "0"], "cycles"),
    (["--set", "lift.rpm=0"], "lift.rpm = 0 1/min is outside its range [1, 20000] 1/min"),
    (["--set", "hydraulic.C_d=2"], "C_d"),
    (["--set", "controller.eta=3"], "controller.eta: component controller has no parameter 'eta'"),
    (["--set", "engine.rpm=1"], "engine.rpm: the loop has no component 'engine'"),
])
def test_a_bad_value_is_refused_in_one_line_naming_it_before_anything_runs(args, names, capsys, monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("the loop ran before its values were checked")

    monkeypatch.setattr(cycles, "run_cycles", refuse)
    assert main(["loop", *args]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and names in err, err


def test_the_speeds_fill_the_cycles_with_the_last_one():
    assert cycles.loop_speeds("8000,6000", 4) == [8000.0, 6000.0, 6000.0, 6000.0]
    with pytest.raises(InputError, match="lift.rpm"):
        cycles.loop_speeds("8000,0", 3)


def test_speeds_per_cycle_an_order_and_learning_as_given():
    """Two cycles at 8000 then 7000 rpm, the plant first, learning on: the figures the command
    writes and prints are those of run_cycles with the same values."""
    r = cycles.run_loop("2", order="plant first", rpm="8000,7000", sets={"controller.learning": "1"})
    want = cycles.run_cycles(2, "gauss-seidel", ("lift", "hydraulic", "servo", "piezo", "controller"),
                             {"controller": {"learning": True}}, [8000.0, 7000.0])["cycles"]
    assert [c["error"] for c in r["cycles"]] == [c["error"] for c in want]
    assert r["rpm"] == [8000.0, 7000.0] and r["parameters"] == {"controller": {"learning": True}}
    assert f"    2    7000  {100 * want[1]['error']:9.3f}" in cycles.cycles_table(r["cycles"], "gauss-seidel", r["order"])
