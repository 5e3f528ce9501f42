"""python/examples/paper_experiments.py (the worked example of docs/python.md) runs, draws its
figures and reproduces the paper's two experiments with both models agreeing."""

import json
import os
import subprocess
import sys

from conftest import SOURCE_DIR

EXAMPLE = SOURCE_DIR / "python" / "examples" / "paper_experiments.py"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_paper_experiments_example(tmp_path):
    out = tmp_path / "out"
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "matplotlib"))
    run = subprocess.run([sys.executable, str(EXAMPLE), "--out", str(out)], check=True,
                         capture_output=True, text=True, env=env)
    assert "bond graph vs Newton-Euler" in run.stdout
    for name in ("paper_experiments.png", "straight_line.png", "circle.png"):
        assert (out / name).read_bytes()[:8] == PNG_SIGNATURE, name
    with open(out / "summary.json", encoding="utf-8") as handle:
        summary = json.load(handle)

    straight, circle = summary["straight_line"], summary["circle"]
    for model, (x_m, y_m, theta_rad) in straight["final_pose"].items():
        # Along body -y (= world -Y at theta 0): no drift, no turn, wheel 1 still.
        assert y_m < -1.0 and abs(x_m) < 1e-9 and abs(theta_rad) < 1e-9, model
        assert straight["wheel_1_max_abs_speed_rad_s"][model] < 1e-9, model
    for model, (x_m, y_m, theta_rad) in circle["final_pose"].items():
        # Counter-clockwise turning, the unpowered wheel spun up by friction.
        assert theta_rad > 1.0, model
        assert circle["wheel_1_max_abs_speed_rad_s"][model] > 1.0, model
    for experiment in (straight, circle):
        # The two models agree to within a bound set by the solver tolerance (rtol 1e-6).
        difference = experiment["bond_graph_vs_newton_euler"]
        assert difference["position_m"] < 1e-4
        assert difference["theta_rad"] < 1e-4
        assert difference["wheel_speed_rad_s"] < 1e-2
