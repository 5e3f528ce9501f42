"""Bad input raises twomr.InputError (a ValueError) naming the field, as the server's -32602 data
and twomr-sim's messages name it; unknown robots raise UnknownRobotError; a solver failure raises
twomr.SolverError carrying the time the simulation is back at."""

import math
import pickle

import numpy as np
import pytest

import twomr


def paper_robot(**extra):
    return dict({"id": "r1", "commands": [{"t": 0, "torque": [0, 1, -1]}]}, **extra)


def scenario(**extra):
    return dict({"duration": 0.1, "robots": [paper_robot()]}, **extra)


def field_of(call):
    with pytest.raises(twomr.InputError) as caught:
        call()
    error = caught.value
    assert isinstance(error, ValueError)
    assert error.field in str(error)  # the message names the field too
    return error.field


@pytest.mark.parametrize("bad, field", [
    ({"duration": 0.1}, "robots"),
    ({"robots": [paper_robot()]}, "duration"),
    (scenario(duration=-1), "duration"),
    (scenario(duration=math.nan), "duration"),
    (scenario(extra=1), "extra"),
    (scenario(sample_dt="0.01"), "sample_dt"),
    (scenario(solver={"rtol": 0}), "solver.rtol"),
    (scenario(solver={"max_num_steps": 2.5}), "solver.max_num_steps"),
    (scenario(robots=[paper_robot(), paper_robot()]), "robots[1].id"),
    (scenario(robots=[paper_robot(params={"m": -1})]), "robots[0].params.m"),
    (scenario(robots=[paper_robot(params={"mass": 1})]), "robots[0].params.mass"),
    (scenario(robots=[paper_robot(pose=[0, 0])]), "robots[0].pose"),
    (scenario(robots=[paper_robot(pose=[0, None, 0])]), "robots[0].pose[1]"),
    (scenario(robots=[paper_robot(model="lagrange")]), "robots[0].model"),
    (scenario(robots=[paper_robot(commands=[{"t": 0, "voltage": [1, 2, 3]}])]), "robots[0].commands[0].voltage"),
    (scenario(robots=[paper_robot(commands=[{"t": 0, "torque": [1, 2, object()]}])]),
     "robots[0].commands[0].torque[2]"),
    (scenario(robots=[{1: "r1"}]), "robots[0]"),
    ([scenario()], ""),
])
def test_bad_scenarios_name_the_field(bad, field):
    assert field_of(lambda: twomr.run_scenario(bad)) == field


def test_numpy_values_are_accepted_as_numbers():
    result = twomr.run_scenario(scenario(duration=np.float64(0.1), robots=[paper_robot(pose=np.zeros(3))]))
    assert result.t == 0.1
    assert field_of(lambda: twomr.run_scenario(scenario(robots=[paper_robot(pose=np.array([0, np.inf, 0]))]))) \
        == "robots[0].pose[1]"


def test_bad_simulation_configs_name_the_field():
    assert field_of(lambda: twomr.Simulation([{"id": ""}])) == "robots[0].id"
    assert field_of(lambda: twomr.Simulation([paper_robot()], sample_dt=0)) == "sample_dt"
    assert field_of(lambda: twomr.Simulation([paper_robot()], solver={"atol": -1})) == "solver.atol"
    assert field_of(lambda: twomr.Simulation("r1")) == "robots"
    assert field_of(lambda: twomr.Simulation([paper_robot()], threads=0)) == "threads"
    assert field_of(lambda: twomr.run_scenario(scenario(), threads=1.5)) == "threads"


def test_bad_calls_name_the_field():
    simulation = twomr.Simulation([paper_robot(), {"id": "v1", "drive": "voltage"}])
    assert field_of(lambda: simulation.step(0)) == "dt"
    assert field_of(lambda: simulation.step(-0.1)) == "dt"
    assert field_of(lambda: simulation.step(math.inf)) == "dt"
    assert field_of(lambda: simulation.step("1")) == "dt"
    assert field_of(lambda: simulation.command("r1")) == "torque"
    assert field_of(lambda: simulation.command("r1", torque=[0, 0, 0], voltage=[0, 0, 0])) == "voltage"
    assert field_of(lambda: simulation.command("r1", voltage=[0, 0, 0])) == "voltage"
    assert field_of(lambda: simulation.command("v1", torque=[0, 0, 0])) == "torque"
    assert field_of(lambda: simulation.command("r1", torque=[0, 0])) == "torque"
    assert field_of(lambda: simulation.command("r1", torque=[0, math.nan, 0])) == "torque[1]"
    assert field_of(lambda: simulation.command("r1", torque=[0, 0, 0], at=-1)) == "at"
    simulation.step(0.5)
    assert field_of(lambda: simulation.command("r1", torque=[0, 0, 0], at=0.2)) == "at"
    assert field_of(lambda: simulation.trajectory("r1", since=-1)) == "since"
    assert field_of(lambda: simulation.trajectory("r1", stride=0)) == "stride"
    assert field_of(lambda: simulation.render(8, 100)) == "width"
    assert field_of(lambda: simulation.render(100, 100000)) == "height"
    assert field_of(lambda: simulation.render(100, 100, window=[0, 0, 1])) == "window"
    assert field_of(lambda: simulation.render(100, 100, window=[0, 0, -1, 1])) == "window[2]"
    assert field_of(lambda: simulation.render(100, 100, robots=["r1", "r1"])) == "robots[1]"
    assert field_of(lambda: simulation.render(100, 100, title=3)) == "title"
    # None of the refused calls changed the simulation.
    assert simulation.t == 0.5 and len(simulation.trajectory("r1")) == 51


def test_unknown_robots_raise_unknown_robot_error():
    simulation = twomr.Simulation([paper_robot()])
    for call in (lambda: simulation.state("r2"), lambda: simulation.trajectory("r2"),
                 lambda: simulation.command("r2", torque=[0, 0, 0]), lambda: simulation.stats("r2"),
                 lambda: simulation.drive("r2")):
        with pytest.raises(twomr.UnknownRobotError) as caught:
            call()
        assert caught.value.field == "robot" and caught.value.robot == "r2"
        assert isinstance(caught.value, twomr.InputError)
    with pytest.raises(twomr.UnknownRobotError) as caught:
        simulation.render(100, 100, robots=["r1", "r9"])
    assert caught.value.field == "robots[1]" and caught.value.robot == "r9"


def test_a_solver_failure_raises_solver_error_with_the_time_reached():
    # Too few internal steps per sample interval to start from rest: CVODE gives up in the first
    # interval, and the simulation is back at its last sample, t = 0.
    simulation = twomr.Simulation([paper_robot()], solver={"max_num_steps": 30})
    with pytest.raises(twomr.SolverError) as caught:
        simulation.step(1.0)
    error = caught.value
    assert isinstance(error, RuntimeError) and not isinstance(error, ValueError)
    assert error.t == 0.0 == simulation.t
    assert error.cvode_flag < 0 and "max_num_steps" in str(error)
    assert len(simulation.trajectory("r1")) == 1
    assert simulation.state("r1")["t"] == 0.0
    with pytest.raises(twomr.SolverError) as caught:
        twomr.run_scenario(scenario(solver={"max_num_steps": 30}))
    assert caught.value.t == 0.0


def test_errors_pickle_with_their_attributes():
    for error in (twomr.InputError("dt: dt must be > 0", "dt"), twomr.UnknownRobotError("robot: x", "robot", "x"),
                  twomr.SolverError("failed", 0.25, -1), twomr.RenderError("no context", "context")):
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is type(error) and str(copy) == str(error) and copy.__dict__ == error.__dict__
