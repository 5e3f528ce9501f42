"""twomr.sweep: parameter sweeps and Monte Carlo studies of a scenario, run on Dask distributed.

A sweep is a base scenario plus what varies, addressed by JSON Pointer (RFC 6901) into it:

    grid (full factorial, the first pointer varying slowest):
        {"scenario": {...}, "grid": {"/robots/0/params/mu_w": [0.1, 0.2, 0.3],
                                     "/robots/0/commands/0/torque/1": [0.1, 0.2]}}
    Monte Carlo (samples runs; uniform [low, high), normal [mean, std], choice [values...]):
        {"scenario": {...}, "samples": 100, "seed": 7,
         "random": {"/robots/0/params/m": {"uniform": [9, 10]},
                    "/robots/0/pose/2": {"normal": [0, 0.1]},
                    "/robots/0/preset": {"choice": ["paper"]}}}

run(spec, scheduler=None) -> pandas.DataFrame, one row per run and robot: "run" (the run's index),
one column per pointer (named by it) with the value the run used, "robot", then "t" (s), "X",
"Y" (m), "theta" (rad) at the end, "path_length_m", "energy_supplied_J", "energy_dissipated_J",
"max_slip_m_s" and "error" (None, or the message of the run's failure, whose other columns are
then NaN). The rows are in run order, then the scenario's robot order.

Reproducible: run i of a Monte Carlo sweep draws its values from
numpy.random.Generator(numpy.random.PCG64(numpy.random.SeedSequence(seed, spawn_key=(i,)))), one
variable after the other in the order the spec lists them, so the runs depend on the spec and
the seed only, never on the cluster, the number of workers or how runs are grouped into tasks.

scheduler: None starts a Dask LocalCluster on this machine (one single-threaded worker process per
core) and closes it at the end; "tcp://host:8786" runs on that cluster (every worker needs the same
twomr package); a distributed.Client runs on its cluster; "serial" runs in this process without
Dask. Runs are grouped into tasks of runs_per_task runs, by default chosen from a measurement of
Dask's per-task overhead against one run's time (task_size()).

The command line: python3 -m twomr.sweep SWEEP.json [--scheduler ADDR] [--out results.csv].
docs/python.md "Sweeps" has the whole guide, cluster set-up included.
"""

import itertools
import json
import math
import os
import sys
import time

from .._errors import InputError, SolverError

__all__ = ["SweepSpecError", "Sweep", "parse", "run", "run_batch", "task_size",
           "measure_task_overhead", "RESULT_COLUMNS"]

# What each run reports per robot, after "run", the pointers and "robot".
RESULT_COLUMNS = ("t", "X", "Y", "theta", "path_length_m", "energy_supplied_J",
                  "energy_dissipated_J", "max_slip_m_s")

# A task should cost at least this many times Dask's per-task overhead in runs, and each worker
# should get several tasks, so that a lost worker costs little and the load evens out.
OVERHEAD_FACTOR = 20
TASKS_PER_WORKER = 4


class SweepSpecError(ValueError):
    """A sweep spec that cannot be run: `field` names the part at fault ("grid./robots/0/x", ...)."""

    def __init__(self, message, field=""):
        super().__init__(message)
        self.field = field

    def __reduce__(self):
        return (type(self), (str(self), self.field))


# ---- JSON Pointer (RFC 6901) -------------------------------------------------------------------

def _tokens(pointer, field):
    if not isinstance(pointer, str):
        raise SweepSpecError(f"{field}: a JSON Pointer must be a string", field)
    if pointer == "":
        raise SweepSpecError(f"{field}: the empty pointer names the whole scenario; name a value in it", field)
    if not pointer.startswith("/"):
        raise SweepSpecError(f"{field}: a JSON Pointer starts with '/' (RFC 6901), got {pointer!r}", field)
    tokens = []
    for raw in pointer[1:].split("/"):
        rest = raw.replace("~0", "").replace("~1", "")
        if "~" in rest:
            raise SweepSpecError(f"{field}: '~' must be followed by 0 or 1 in a JSON Pointer, in {raw!r}", field)
        tokens.append(raw.replace("~1", "/").replace("~0", "~"))
    return tokens


def _index(token, array, pointer, field):
    if token == "-" or not token.isdigit() or (len(token) > 1 and token[0] == "0"):
        raise SweepSpecError(f"{field}: {pointer!r}: {token!r} is not an index of an array", field)
    i = int(token)
    if i >= len(array):
        raise SweepSpecError(f"{field}: {pointer!r} is not in the scenario: index {i} of an array of "
                             f"{len(array)}", field)
    return i


def _check_pointer(scenario, pointer, field):
    """Resolves the pointer against the base scenario. Array indices must exist; an object member
    may be absent (it is then added, like a parameter override the base scenario does not give),
    and so may the objects leading to it; a step into a number or a string is an error."""
    node = scenario
    tokens = _tokens(pointer, field)
    for depth, token in enumerate(tokens):
        if isinstance(node, list):
            node = node[_index(token, node, pointer, field)]
        elif isinstance(node, dict):
            if token not in node:
                return tokens
            node = node[token]
        else:
            where = "/" + "/".join(tokens[:depth]) if depth else "the scenario"
            raise SweepSpecError(f"{field}: {pointer!r} is not in the scenario: {where} is a "
                                 f"{type(node).__name__}, not an object or array", field)
    return tokens


def _set(scenario, tokens, value):
    node = scenario
    for token in tokens[:-1]:
        if isinstance(node, list):
            node = node[int(token)]
        else:
            node = node.setdefault(token, {})
    last = tokens[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def _copy(value):
    # The scenario is plain JSON: a JSON round trip is a deep copy that also refuses non-JSON.
    return json.loads(json.dumps(value))


# ---- the spec ------------------------------------------------------------------------------------

def _number(value, field):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SweepSpecError(f"{field} must be a finite number, got {value!r}", field)
    return float(value)


def _distribution(spec, field):
    if not isinstance(spec, dict) or len(spec) != 1:
        raise SweepSpecError(f"{field} must be one of {{\"uniform\": [low, high]}}, {{\"normal\": [mean, std]}}, "
                             f"{{\"choice\": [values...]}}, got {spec!r}", field)
    (kind, args), = spec.items()
    where = f"{field}.{kind}"
    if kind == "uniform" or kind == "normal":
        if not isinstance(args, list) or len(args) != 2:
            raise SweepSpecError(f"{where} must be [{'low, high' if kind == 'uniform' else 'mean, std'}]", where)
        a = _number(args[0], f"{where}[0]")
        b = _number(args[1], f"{where}[1]")
        if kind == "uniform" and not a < b:
            raise SweepSpecError(f"{where}: low ({a}) must be less than high ({b})", where)
        if kind == "normal" and not b >= 0:
            raise SweepSpecError(f"{where}[1]: the standard deviation must be >= 0, got {b}", f"{where}[1]")
        return (kind, a, b)
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise SweepSpecError(f"{where} must be a non-empty list of values", where)
        return (kind, _copy(args))
    raise SweepSpecError(f"{field}: unknown distribution {kind!r} (uniform, normal or choice)", field)


class Sweep:
    """A parsed sweep spec: the base scenario, the pointers and how run i gets its values."""

    def __init__(self, spec):
        if isinstance(spec, Sweep):
            spec = spec.spec
        if not isinstance(spec, dict):
            raise SweepSpecError("sweep spec: an object with \"scenario\" and \"grid\" or \"random\"")
        known = {"scenario", "grid", "samples", "seed", "random", "description", "name"}
        for key in spec:
            if key not in known:
                raise SweepSpecError(f"{key}: unknown field of the sweep spec ({', '.join(sorted(known))})", key)
        if "scenario" not in spec or not isinstance(spec["scenario"], dict):
            raise SweepSpecError("scenario: the sweep spec needs it, an object (a scenario file's contents)",
                                 "scenario")
        self.spec = _copy(spec)
        self.scenario = self.spec["scenario"]
        has_grid = "grid" in spec
        has_random = "random" in spec or "samples" in spec or "seed" in spec
        if has_grid == has_random:
            where = "grid" if has_grid else "random"
            raise SweepSpecError(f"{where}: give either \"grid\" or \"samples\", \"seed\" and \"random\" "
                                 "(Monte Carlo)", where)
        self.kind = "grid" if has_grid else "random"
        if has_grid:
            grid = self.spec["grid"]
            if not isinstance(grid, dict) or not grid:
                raise SweepSpecError("grid must be an object {pointer: [values...]} with at least one pointer", "grid")
            self.pointers = list(grid)
            self.values = []
            for pointer, values in grid.items():
                field = f"grid.{pointer}"
                if not isinstance(values, list) or not values:
                    raise SweepSpecError(f"{field} must be a non-empty list of values", field)
                self.values.append(values)
            self.size = math.prod(len(v) for v in self.values)
        else:
            for key in ("samples", "seed", "random"):
                if key not in spec:
                    raise SweepSpecError(f"{key}: a Monte Carlo sweep needs it", key)
            samples, seed = spec["samples"], spec["seed"]
            if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
                raise SweepSpecError(f"samples must be an integer >= 1, got {samples!r}", "samples")
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise SweepSpecError(f"seed must be an integer >= 0, got {seed!r}", "seed")
            random = self.spec["random"]
            if not isinstance(random, dict) or not random:
                raise SweepSpecError("random must be an object {pointer: distribution} with at least one pointer",
                                     "random")
            self.pointers = list(random)
            self.distributions = [_distribution(d, f"random.{p}") for p, d in random.items()]
            self.size = samples
            self.seed = seed
        section = self.kind
        self.tokens = [_check_pointer(self.scenario, p, f"{section}.{p}") for p in self.pointers]
        self._check_structure()

    def values_of(self, i):
        """The values run i gives the pointers, in their order."""
        if not 0 <= i < self.size:
            raise IndexError(f"run {i} of a sweep of {self.size}")
        if self.kind == "grid":
            values = []
            for options in reversed(self.values):  # the last pointer varies fastest
                i, j = divmod(i, len(options))
                values.append(options[j])
            return [_copy(v) for v in reversed(values)]
        import numpy as np
        generator = np.random.Generator(np.random.PCG64(np.random.SeedSequence(self.seed, spawn_key=(i,))))
        values = []
        for distribution in self.distributions:
            if distribution[0] == "uniform":
                values.append(float(generator.uniform(distribution[1], distribution[2])))
            elif distribution[0] == "normal":
                values.append(float(generator.normal(distribution[1], distribution[2])))
            else:
                options = distribution[1]
                values.append(_copy(options[int(generator.integers(len(options)))]))
        return values

    def scenario_of(self, i, values=None):
        """The scenario of run i: the base scenario with run i's values (values_of(i)) in place."""
        scenario = _copy(self.scenario)
        for tokens, value in zip(self.tokens, self.values_of(i) if values is None else values):
            _set(scenario, tokens, value)
        return scenario

    def _check_structure(self):
        # The first run's scenario is read by the library's own parser: a pointer to a field that
        # does not exist ("/robots/0/params/mu_x") is a bad spec, found before anything runs. A bad
        # value in one run (a negative mass) is that run's failure, a row with its error.
        from .._twomr import _check_scenario
        try:
            _check_scenario(self.scenario_of(0))
        except InputError as e:
            message = str(e)
            # A pointer through a member the base scenario lacks makes it an object on the way:
            # right for "params", wrong for an array such as "pose", which the parser then refuses.
            for p in self.pointers:
                field = _pointer_field(p)
                if e.field and field != e.field and field.startswith(e.field) and field[len(e.field)] in ".[":
                    raise SweepSpecError(f"{self.kind}.{p}: {p!r} is not in the scenario: {e.field} is missing "
                                         f"there, give it in the base scenario ({message})", f"{self.kind}.{p}") from None
            culprit = next((p for p in self.pointers if _pointer_field(p) == e.field), None)
            if "unknown " in message or culprit is None:
                where = f"{self.kind}.{culprit}" if culprit else f"scenario.{e.field}" if e.field else "scenario"
                raise SweepSpecError(f"{where}: {message}", where) from None


def _pointer_field(pointer):
    """The library's field path of a pointer: /robots/0/params/m -> robots[0].params.m."""
    path = ""
    for token in _tokens(pointer, "pointer"):
        path += f"[{token}]" if token.isdigit() else (f".{token}" if path else token)
    return path


def parse(spec):
    """The spec checked (SweepSpecError naming the field at fault), as a Sweep."""
    return Sweep(spec)


# ---- running -------------------------------------------------------------------------------------

def _run_one(sweep, i):
    """The rows of run i: [run, values..., robot, t, X, Y, theta, ..., error] per robot."""
    from .._twomr import _summarize
    values = sweep.values_of(i)
    scenario = sweep.scenario_of(i, values)
    try:
        summaries = _summarize(scenario)
    except (InputError, SolverError) as e:
        robots = scenario.get("robots") if isinstance(scenario, dict) else None
        ids = [r.get("id") if isinstance(r, dict) else None for r in robots] if isinstance(robots, list) else [None]
        nan = [math.nan] * len(RESULT_COLUMNS)
        return [[i, *values, robot, *nan, f"{type(e).__name__}: {e}"] for robot in (ids or [None])]
    return [[i, *values, s[0], *s[1:], None] for s in summaries]


def run_batch(spec, first, count):
    """The rows of runs first .. first + count - 1 (what one Dask task computes)."""
    sweep = spec if isinstance(spec, Sweep) else Sweep(spec)
    rows = []
    for i in range(first, min(first + count, sweep.size)):
        rows.extend(_run_one(sweep, i))
    return rows


def _noop(_):
    return None


def measure_task_overhead(client, tasks=50):
    """Dask's cost per task (s): the time a batch of empty tasks takes through the cluster, per task."""
    start = time.perf_counter()
    futures = client.map(_noop, range(tasks), key=[f"twomr-overhead-{os.getpid()}-{time.time_ns()}-{k}"
                                                   for k in range(tasks)])
    client.gather(futures)
    return (time.perf_counter() - start) / tasks


def task_size(runs, workers, overhead_s, run_s):
    """Runs per task: enough that Dask's overhead is at most 1/OVERHEAD_FACTOR of a task's time,
    but no more than gives each worker TASKS_PER_WORKER tasks (balance, and little lost to a dead
    worker)."""
    wanted = math.ceil(OVERHEAD_FACTOR * overhead_s / max(run_s, 1e-9))
    balanced = math.ceil(runs / max(1, workers * TASKS_PER_WORKER))
    return max(1, min(wanted, balanced))


def _frame(sweep, rows):
    import pandas as pd
    columns = ["run", *sweep.pointers, "robot", *RESULT_COLUMNS, "error"]
    frame = pd.DataFrame(rows, columns=columns)
    for name in RESULT_COLUMNS:
        frame[name] = frame[name].astype("float64")
    frame["run"] = frame["run"].astype("int64")
    return frame


class _Callback:
    """progress=callable: called with (runs done, runs in all) after each task."""

    def __init__(self, function, total):
        self.function, self.total, self.done = function, total, 0

    def update(self, runs):
        self.done += runs
        self.function(self.done, self.total)

    def close(self):
        pass


def _progress(progress, total):
    if callable(progress):
        return _Callback(progress, total)
    return _Bar(total) if progress else None


class _Bar:
    """A plain progress bar on stderr: runs done of all."""

    def __init__(self, total, stream=None):
        self.total, self.done, self.stream = total, 0, stream or sys.stderr
        self._shown = -1
        self.update(0)

    def update(self, runs):
        self.done += runs
        percent = 100 * self.done // max(1, self.total)
        if percent != self._shown:
            self._shown = percent
            filled = percent * 30 // 100
            self.stream.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} runs")
            self.stream.flush()

    def close(self):
        self.stream.write("\n")
        self.stream.flush()


def run(spec, scheduler=None, *, runs_per_task=None, progress=False, stats=None):
    """Runs the sweep and returns its DataFrame (see the module's help). scheduler: None (a
    LocalCluster on this machine), "tcp://host:port", a distributed.Client, or "serial".
    runs_per_task: the task size (default from task_size()). progress: True for a bar on stderr,
    or a callable, called with (runs done, runs in all) as tasks finish.
    stats: a dict, if given, filled with what was measured and chosen (task_overhead_s, run_s,
    runs_per_task, tasks, workers)."""
    sweep = Sweep(spec)
    if runs_per_task is not None and (isinstance(runs_per_task, bool) or not isinstance(runs_per_task, int)
                                      or runs_per_task < 1):
        raise SweepSpecError(f"runs_per_task must be an integer >= 1, got {runs_per_task!r}", "runs_per_task")
    if scheduler == "serial":
        bar = _progress(progress, sweep.size)
        rows = []
        for i in range(sweep.size):
            rows.extend(_run_one(sweep, i))
            if bar:
                bar.update(1)
        if bar:
            bar.close()
        return _frame(sweep, rows)

    from distributed import Client, LocalCluster, as_completed
    cluster = client = None
    own_client = not isinstance(scheduler, Client)
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        elif isinstance(scheduler, str):
            client = Client(scheduler)
        elif isinstance(scheduler, Client):
            client = scheduler
        else:
            raise SweepSpecError(f"scheduler must be None, an address such as 'tcp://host:8786', a "
                                 f"distributed.Client or 'serial', got {scheduler!r}", "scheduler")
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        if runs_per_task is None:
            overhead = measure_task_overhead(client)
            # This machine's time for one run, for the task size only: the fastest of three, as
            # the first pays for warming up (caches, the model's first build).
            run_s = math.inf
            for _ in range(3):
                start = time.perf_counter()
                _run_one(sweep, 0)
                run_s = min(run_s, time.perf_counter() - start)
            runs_per_task = task_size(sweep.size, workers, overhead, run_s)
            if stats is not None:
                stats.update(task_overhead_s=overhead, run_s=run_s)
        firsts = list(range(0, sweep.size, runs_per_task))
        if stats is not None:
            stats.update(runs_per_task=runs_per_task, tasks=len(firsts), workers=workers)
        # The spec goes to the cluster once; each task names its runs by their indices only.
        spec_future = client.scatter(sweep.spec, broadcast=True)
        token = f"{os.getpid()}-{time.time_ns()}"
        futures = [client.submit(run_batch, spec_future, first, runs_per_task, key=f"twomr-sweep-{token}-{first}",
                                 pure=False)
                   for first in firsts]
        first_of = {future.key: first for future, first in zip(futures, firsts)}
        results = {}
        bar = _progress(progress, sweep.size)
        # with_results: results come back in batches as tasks finish, not one round trip each.
        for future, rows in as_completed(futures, with_results=True):
            first = first_of[future.key]
            results[first] = rows
            if bar:
                bar.update(min(runs_per_task, sweep.size - first))
        if bar:
            bar.close()
        return _frame(sweep, [row for first in firsts for row in results[first]])
    finally:
        if client is not None and own_client:
            client.close()
        if cluster is not None:
            cluster.close()
