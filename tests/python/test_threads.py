"""Two Python threads stepping two simulations give the results of one thread, and the GIL is
released while a simulation integrates: another thread's Python code runs meanwhile."""

import sys
import threading
import time

import twomr
from conftest import assert_same_state, assert_same_trajectory

ROBOTS = [
    {"id": "bg", "model": "bond-graph", "commands": [{"t": 0, "torque": [0, 1, 1]}, {"t": 0.7, "torque": [0.3, -1, 1]}]},
    {"id": "ne", "model": "newton-euler", "drive": "voltage",
     "commands": [{"t": 0, "voltage": [6, -6, 0]}, {"t": 1.05, "voltage": [0, 0, 0]}]},
]
OTHER = [dict(robot, pose=[1, 2, 0.5]) for robot in ROBOTS]
STEPS = [0.25, 0.333, 0.417, 0.5, 0.5]


def run(simulation):
    for dt in STEPS:
        simulation.step(dt)
    return simulation


def assert_same_simulation(a, b):
    for robot_id in a.robots:
        assert_same_trajectory(a.trajectory(robot_id), b.trajectory(robot_id), robot_id)
        assert_same_state(a.state(robot_id), b.state(robot_id), robot_id)


def test_two_threads_stepping_two_simulations_equal_one_thread():
    expected = [run(twomr.Simulation(ROBOTS)), run(twomr.Simulation(OTHER))]
    simulations = [twomr.Simulation(ROBOTS), twomr.Simulation(OTHER, threads=2)]
    errors = []

    def work(simulation):
        try:
            run(simulation)
        except BaseException as error:  # noqa: BLE001 - reported by the main thread
            errors.append(error)

    threads = [threading.Thread(target=work, args=(s,)) for s in simulations]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    for got, want in zip(simulations, expected):
        assert got.t == want.t
        assert_same_simulation(got, want)


def test_two_threads_sharing_one_simulation_take_turns():
    # Each call holds the simulation's lock: the steps of two threads interleave whole.
    shared = twomr.Simulation(ROBOTS)
    threads = [threading.Thread(target=lambda: [shared.step(0.1) for _ in range(10)]) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    alone = twomr.Simulation(ROBOTS)
    for _ in range(20):
        alone.step(0.1)
    assert shared.t == alone.t
    assert_same_simulation(shared, alone)


def counter_advances_during(call, attempts=20):
    """How far another thread's Python loop counted while call() ran, per attempt.

    With a switch interval far longer than the test, a thread holding the GIL keeps it until it
    blocks. The counting thread gives it up at every sleep(0); this thread reads the count just
    before and just after call() without blocking in between. So the count can only grow across
    the call if the call itself let the GIL go while it worked: one that holds the GIL always
    leaves the count unchanged. One that releases it lets the counter run unless it ends before
    the OS schedules the counter at all, hence a few attempts, stopping at the first that counted.
    """
    count = 0
    stop = threading.Event()
    ready = threading.Event()

    def counter():
        nonlocal count
        ready.set()
        while not stop.is_set():
            count += 1
            time.sleep(0)

    advanced = []
    old_interval = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    thread = threading.Thread(target=counter)
    try:
        thread.start()
        ready.wait()
        for _ in range(attempts):
            work = call()
            before = count
            work()
            advanced.append(count - before)
            if advanced[-1] > 0:
                break
    finally:
        stop.set()
        sys.setswitchinterval(old_interval)
        thread.join()
    return advanced


SIX_ROBOTS = [dict(robot, id=f"{robot['id']}{k}") for robot in ROBOTS for k in range(3)]


def test_the_gil_is_released_while_a_step_integrates():
    def prepare():
        simulation = twomr.Simulation(SIX_ROBOTS)  # made outside the counted window
        return lambda: simulation.step(3.0)

    advanced = counter_advances_during(prepare)
    assert advanced[-1] > 0, f"the counter never ran during a step: {advanced}"


def test_run_scenario_releases_the_gil_too():
    scenario = {"duration": 3.0, "robots": SIX_ROBOTS}
    advanced = counter_advances_during(lambda: lambda: twomr.run_scenario(scenario))
    assert advanced[-1] > 0, f"the counter never ran during run_scenario: {advanced}"


def test_render_releases_the_gil_too():
    simulation = twomr.Simulation(SIX_ROBOTS)
    simulation.step(1.0)
    simulation.render(64, 64)  # the thread's off-screen context, made before the counted calls
    advanced = counter_advances_during(lambda: lambda: simulation.render(1200, 900))
    assert advanced[-1] > 0, f"the counter never ran during render: {advanced}"
