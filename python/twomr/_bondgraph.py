"""twomr.bondgraph_simulate: any bond graph in twomr's exchange format, run in process.

The same run as the server's bondgraph.simulate and ``twomr-sim bondgraph run`` (one reader, one
integrator loop, the same bits), with the sampled series as NumPy arrays.
"""

import json

import numpy as np

from ._twomr import _bondgraph_simulate


def bondgraph_simulate(graph, *, duration, inputs=None, sample_dt=None, solver=None, outputs=None):
    """bondgraph_simulate(graph, *, duration, inputs=None, sample_dt=None, solver=None, outputs=None) -> dict

    graph      a bond graph in the exchange format (docs/bondgraph-format.md), as a dict
    duration   simulated time (s), > 0
    inputs     {name: value} or {name: [[t, value], ...]}, piecewise constant (default: all 0)
    sample_dt  the sample interval (s), default 0.01
    solver     {"rtol", "atol", "max_step", "max_num_steps", "analytic_jacobian", "method"}, method
               "auto" (CVODE, or IDA on the DAE path), "cvode" or "ida"
    outputs    [{"state": NAME} | {"effort": BOND} | {"flow": BOND}], default every state and every
               bond's effort and flow

    Returns the result of bondgraph.simulate (docs/protocol.md) as a dict, with "t", every output's
    "values" and the energy audit's series as NumPy arrays; "series" maps each output's name to
    its array. Raises InputError naming the field at fault, SolverError with the time reached.
    """
    spec = {"graph": graph, "duration": duration}
    for key, value in (("inputs", inputs), ("sample_dt", sample_dt), ("solver", solver), ("outputs", outputs)):
        if value is not None:
            spec[key] = value
    result = json.loads(_bondgraph_simulate(spec))
    result["t"] = np.asarray(result["t"], dtype=float)
    for output in result["outputs"]:
        output["values"] = np.asarray(output["values"], dtype=float)
    result["series"] = {output["name"]: output["values"] for output in result["outputs"]}
    for key in ("supplied_J", "dissipated_J", "stored_J", "residual_J"):
        result["energy"][key] = np.asarray(result["energy"][key], dtype=float)
    return result
