"""twomr.bondgraph_simulate against `twomr-sim bondgraph run` bit for bit on the shipped example
graphs (bondgraphs/), its arrays, and its errors; the command line's exit statuses."""

import json
import subprocess

import numpy as np
import pytest

import twomr
from conftest import SOURCE_DIR, assert_same_bits

GRAPHS = SOURCE_DIR / "bondgraphs"


def load(name):
    with open(GRAPHS / name, encoding="utf-8") as handle:
        return json.load(handle)


def run_twomr_sim(twomr_sim, *args):
    return subprocess.run([twomr_sim, "bondgraph", "run", *map(str, args)], capture_output=True, timeout=120)


@pytest.mark.parametrize("graph, inputs, path", [
    ("geared-inertias.json", "geared-inertias-inputs.json", "eliminated"),
    ("resistor-loop.json", None, "dae"),
])
def test_bondgraph_simulate_equals_twomr_sim_bit_for_bit(twomr_sim, tmp_path, graph, inputs, path):
    out = tmp_path / "result.json"
    args = [GRAPHS / graph, "--duration", "0.5", "--sample-dt", "0.02", "--out", out]
    if inputs:
        args += ["--inputs", GRAPHS / inputs]
    p = run_twomr_sim(twomr_sim, *args)
    assert p.returncode == 0, p.stderr.decode()
    expected = json.loads(out.read_text(encoding="utf-8"))
    result = twomr.bondgraph_simulate(load(graph), duration=0.5, sample_dt=0.02,
                                      inputs=load(inputs) if inputs else None)
    assert result["path"] == expected["path"] == path
    assert result["causality"] == expected["causality"]
    assert result["report"] == expected["report"]
    assert isinstance(result["t"], np.ndarray) and result["t"].shape == (26,)
    assert_same_bits(result["t"], expected["t"], "t")
    assert [o["name"] for o in result["outputs"]] == [o["name"] for o in expected["outputs"]]
    for mine, theirs in zip(result["outputs"], expected["outputs"]):
        assert_same_bits(mine["values"], theirs["values"], mine["name"])
        assert result["series"][mine["name"]] is mine["values"]
    for key in ("supplied_J", "dissipated_J", "stored_J", "residual_J"):
        assert_same_bits(result["energy"][key], expected["energy"][key], key)


def test_outputs_and_the_ida_path():
    result = twomr.bondgraph_simulate(load("geared-inertias.json"), duration=0.2, inputs={"tau": 0.8},
                                      solver={"method": "ida", "rtol": 1e-8, "atol": 1e-10},
                                      outputs=[{"flow": "b_J1"}, {"state": "J2.effort"}])
    assert result["solver"] == "ida" and result["path"] == "dae"
    assert list(result["series"]) == ["b_J1.flow", "J2.effort"]
    # J1 + n^2 J2 driven by tau through a bearing: f = tau/(n^2 b) (1 - exp(-n^2 b t/J)).
    J1, J2, n, b, tau = 2e-3, 5e-2, 0.25, 0.3, 0.8
    J = J1 + n * n * J2
    expected = tau / (n * n * b) * (1 - np.exp(-n * n * b * result["t"] / J))
    np.testing.assert_allclose(result["series"]["b_J1.flow"], expected, rtol=0, atol=1e-5)


def test_errors_name_the_field():
    graph = load("geared-inertias.json")
    cases = [
        (dict(duration=-1), "duration"),
        (dict(duration=1, inputs={"tua": 1}), "inputs.tua"),
        (dict(duration=1, outputs=[{"state": "J2"}]), "outputs[0].state"),
        (dict(duration=1, solver={"method": "euler"}), "solver.method"),
    ]
    for kwargs, field in cases:
        with pytest.raises(twomr.InputError) as caught:
            twomr.bondgraph_simulate(graph, **kwargs)
        assert caught.value.field == field, str(caught.value)
    broken = json.loads(json.dumps(graph))
    broken["elements"][2]["inertance"] = -1
    with pytest.raises(twomr.InputError) as caught:
        twomr.bondgraph_simulate(broken, duration=1)
    assert caught.value.field == "graph.elements.J1.inertance"


def test_command_line_errors(twomr_sim, tmp_path):
    graph = GRAPHS / "geared-inertias.json"
    assert run_twomr_sim(twomr_sim, graph).returncode == 2  # no --duration
    assert run_twomr_sim(twomr_sim, graph, "--duration", "0").returncode == 2
    assert run_twomr_sim(twomr_sim, tmp_path / "missing.json", "--duration", "1").returncode == 2
    bad_inputs = tmp_path / "inputs.json"
    bad_inputs.write_text('{"tau": [[0.5, 1], [0.1, 2]]}', encoding="utf-8")
    p = run_twomr_sim(twomr_sim, graph, "--duration", "1", "--inputs", bad_inputs)
    assert p.returncode == 2
    assert "tau[1][0]" in p.stderr.decode()
