"""`cmake --install` puts the package where the interpreter looks under the prefix, and the
installed copy imports and runs on its own (no build tree on the path)."""

import os
import subprocess
import sys
import sysconfig
from pathlib import Path


def test_cmake_install_gives_an_importable_package(tmp_path):
    build_dir = os.environ["TWOMR_BUILD_DIR"]
    cmake = os.environ.get("TWOMR_CMAKE", "cmake")
    prefix = tmp_path / "prefix"
    subprocess.run([cmake, "--install", build_dir, "--component", "python", "--prefix", str(prefix)],
                   check=True, capture_output=True)
    installed = sorted(p.relative_to(prefix) for p in prefix.rglob("*") if p.is_file())
    packages = {p.parent for p in installed}
    package = min(packages, key=lambda p: len(p.parts))
    assert packages == {package, package / "sweep"}, installed
    assert {p.name for p in installed if p.parent == package} >= {"__init__.py", "_errors.py"}
    assert {p.name for p in installed if p.parent == package / "sweep"} == {"__init__.py", "__main__.py"}
    assert any(p.name.startswith("_twomr") and p.suffix == ".so" for p in installed)

    # The directory is this interpreter's site directory for a prefix (Debian: under /usr/local
    # it is lib/python3.X/dist-packages, which /usr/bin/python3 searches).
    scheme = sysconfig.get_default_scheme()
    scheme = scheme if scheme == "posix_local" else "posix_prefix"
    site = Path(sysconfig.get_path("platlib", scheme, vars={"base": "/B", "platbase": "/B"}))
    assert package.parent == site.relative_to("/B/local" if scheme == "posix_local" else "/B")
    assert package.name == "twomr"

    code = ("import twomr; print(twomr.__file__); "
            "s = twomr.Simulation([{'id': 'r1', 'commands': [{'t': 0, 'torque': [0, 1, -1]}]}]); "
            "s.step(0.5); print(s.state('r1')['pose'][1] < 0); import twomr.sweep; "
            "print(len(twomr.sweep.run({'scenario': {'duration': 0.1, 'robots': [{'id': 'r'}]}, "
            "'grid': {'/robots/0/params/m': [9, 10]}}, scheduler='serial')))")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(prefix / package.parent)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         env=env, cwd=tmp_path).stdout.split()
    assert Path(out[0]).resolve() == (prefix / package / "__init__.py").resolve()
    assert out[1] == "True"
    assert out[2] == "2"
