"""Builds the package's compiled part, twomr._twomr, with the project's CMake (the CMakeLists.txt
one folder up) and puts it into the wheel next to the Python files.

    pip install --no-build-isolation .     # offline, with Debian's setuptools (docs/python.md)

CMake is configured for the interpreter that runs this (sys.executable), without the tests and
benchmarks; ccache is used when it is on PATH. CMAKE_BUILD_PARALLEL_LEVEL sets the build's jobs.
TWOMR_PREBUILT_MODULE=/path/to/_twomr.cpython-*.so packages that module as it is instead of building
one (the module a `cmake --build` made for this interpreter; tests/python/test_install.py uses it to
check pip's part, the package and its metadata, in seconds).
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def project_version():
    text = (ROOT / "CMakeLists.txt").read_text(encoding="utf-8")
    return re.search(r"project\(twomr VERSION ([0-9.]+)", text).group(1)


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        target = Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        prebuilt = os.environ.get("TWOMR_PREBUILT_MODULE")
        if prebuilt:
            shutil.copy2(prebuilt, target)
            return
        build_dir = Path(self.build_temp).resolve() / "cmake"
        configure = ["cmake", "-S", str(ROOT), "-B", str(build_dir),
                     "-DCMAKE_BUILD_TYPE=Release",
                     f"-DPython3_EXECUTABLE={sys.executable}",
                     "-DTWOMR_BUILD_TESTS=OFF", "-DTWOMR_BUILD_BENCH=OFF", "-DTWOMR_BUILD_PYTHON=ON"]
        if shutil.which("ccache"):
            configure.append("-DCMAKE_CXX_COMPILER_LAUNCHER=ccache")
        subprocess.run(configure, check=True)
        build = ["cmake", "--build", str(build_dir), "--target", "twomr_python"]
        if self.parallel:
            build += ["-j", str(self.parallel)]
        subprocess.run(build, check=True)
        built = sorted((build_dir / "python" / "twomr").glob("_twomr*.so"))
        if len(built) != 1:
            raise RuntimeError(f"expected one compiled module in {build_dir / 'python' / 'twomr'}, found {built}")
        shutil.copy2(built[0], target)


setup(
    version=project_version(),
    ext_modules=[CMakeExtension("twomr._twomr")],
    cmdclass={"build_ext": CMakeBuild},
)
