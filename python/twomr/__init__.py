"""twomr: simulations of three-wheeled omnidirectional mobile robots, in process.

The same simulation library as twomr-server and twomr-sim (a bond-graph model and an independent
Newton-Euler model, integrated with SUNDIALS CVODE), called directly from Python: no server, and
results as NumPy arrays. The numbers are bit for bit those of ``twomr-sim run``.

    import json, twomr
    result = twomr.run_scenario(json.load(open("scenarios/paper-circle.json")))
    traj = result.trajectories["bond-graph"]      # traj.t (n,), traj.pose (n, 3), ...
    result.final["newton-euler"]["pose"]           # the final state, as a dict

    sim = twomr.Simulation(robots=[{"id": "r1"}], sample_dt=0.01)
    sim.command("r1", torque=[0, 1, -1])
    sim.step(2.0)
    sim.state("r1")["pose"], sim.trajectory("r1").pose
    open("r1.png", "wb").write(sim.render(800, 600))

Contents:
    run_scenario(scenario, threads=1) -> Result   a scenario dict run to its end
    Simulation(robots, sample_dt=, solver=, ...)  step by step: command, step, state, trajectory, render
    Result, Trajectory                            what they return (run_scenario's trajectories
                                                  also hold current, slip and energy_* per sample)
    InputError (a ValueError, with .field), UnknownRobotError, SolverError (with .t), RenderError
    twomr.sweep (import it)                       grid and Monte Carlo sweeps of a scenario on Dask:
                                                  twomr.sweep.run(spec, scheduler=None) -> DataFrame,
                                                  python3 -m twomr.sweep SWEEP.json

Bad input raises InputError naming the field at fault (e.g. "robots[0].params.m"), checked by the
same code as the server's. The GIL is released while integrating and drawing, so Python threads
stepping different simulations run in parallel. docs/python.md has the whole guide.
"""

from ._errors import InputError, RenderError, SolverError, UnknownRobotError
from ._twomr import Result, Simulation, Trajectory, __version__, run_scenario

__all__ = [
    "run_scenario",
    "Simulation",
    "Result",
    "Trajectory",
    "InputError",
    "UnknownRobotError",
    "SolverError",
    "RenderError",
    "__version__",
]

# The compiled classes show up as twomr.X (help(), repr(), pickling names), not twomr._twomr.X.
for _name in ("Result", "Simulation", "Trajectory", "run_scenario",
              "InputError", "UnknownRobotError", "SolverError", "RenderError"):
    globals()[_name].__module__ = __name__
del _name
