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


def test_pip_install_offline_into_a_virtual_environment(tmp_path):
    """docs/python.md "Installing", way 2: a venv that sees Debian's packages, and `pip install
    --no-build-isolation` of python/, with no package index. The module is the one this build
    made (TWOMR_PREBUILT_MODULE, setup.py): what is checked is pip's part, the package, its
    metadata and its dependencies found offline; setup.py's own CMake build is the one
    `cmake --build` runs, which every other test uses."""
    import shutil
    source = Path(os.environ["TWOMR_SOURCE_DIR"])
    build_dir = Path(os.environ["TWOMR_BUILD_DIR"])
    # pip builds in the folder it is given (build/, twomr.egg-info): a copy, not the checkout.
    tree = tmp_path / "src"
    shutil.copytree(source / "python", tree / "python", ignore=shutil.ignore_patterns("build", "*.egg-info"))
    shutil.copy2(source / "CMakeLists.txt", tree / "CMakeLists.txt")  # setup.py reads the version there
    module = sorted((build_dir / "python" / "twomr").glob("_twomr*.so"))
    assert len(module) == 1, module

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(TWOMR_PREBUILT_MODULE=str(module[0]), PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    done = subprocess.run([str(python), "-m", "pip", "install", "--no-build-isolation", str(tree / "python")],
                          capture_output=True, text=True, env=env, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Successfully installed twomr-" in done.stdout

    code = ("import twomr, twomr.sweep, importlib.metadata as m; print(twomr.__file__); "
            "print(m.version('twomr') == twomr.__version__); "
            "r = twomr.run_scenario({'duration': 0.1, 'robots': [{'id': 'r', 'commands': [{'t': 0, 'torque': [0, 1, -1]}]}]}); "
            "print(r.final['r']['pose'][1] < 0)")
    out = subprocess.run([str(python), "-c", code], check=True, capture_output=True, text=True, env=env,
                         cwd=tmp_path).stdout.split()
    assert Path(out[0]).is_relative_to(venv), out[0]
    assert out[1:] == ["True", "True"]
