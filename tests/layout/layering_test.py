#!/usr/bin/env python3
"""The layers depend one way: every `#include "twomr/<lib>/..."` in a library's sources names a
library that the table below lets it use, and no library reaches into another's src/ folder.
The table is the one README.md ("Layout") draws; change both together."""
import pathlib
import re
import subprocess
import sys
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]

# folder -> (its own include name, the include names it may use besides its own)
LAYERS = {
    "sim/core": ("core", set()),
    "sim/ode": ("ode", {"core"}),
    "sim/bondgraph": ("bondgraph", {"core", "ode"}),
    "sim/robot": ("robot", {"core", "ode", "bondgraph"}),
    "sim/scenario": ("scenario", {"core", "ode", "bondgraph", "robot"}),
    "sim/scene": ("scene", {"core", "ode", "bondgraph", "robot", "scenario", "render"}),
    "protocol": ("protocol", {"core", "ode", "bondgraph", "robot", "scenario"}),
    "render": ("render", set()),
    "server": ("server", {"core", "ode", "bondgraph", "robot", "scenario", "scene", "protocol", "render"}),
    "clients/cpp": ("clients", set()),
}
# Programs on top of the layers: they may use any library, but nothing includes them.
PROGRAMS = {"sim/cli", "python", "bench", "fuzz"}

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.MULTILINE)


SOURCE_SUFFIXES = (".cpp", ".hpp", ".h")


def tracked_sources():
    """The C++ sources git tracks, or, in a tree without git (an exported archive), every one
    outside build folders."""
    try:
        out = subprocess.run(["git", "ls-files", "*.cpp", "*.hpp", "*.h"], cwd=ROOT, check=True,
                             capture_output=True, text=True).stdout
        files = [ROOT / line for line in out.splitlines() if line]
        if files:
            return files
    except (OSError, subprocess.CalledProcessError):
        pass
    return [p for p in ROOT.rglob("*") if p.suffix in SOURCE_SUFFIXES and p.is_file()
            and not any(part.startswith("build") or part == ".git" for part in p.relative_to(ROOT).parts)]


def layer_of(path):
    rel = path.relative_to(ROOT).as_posix()
    for folder in LAYERS:
        if rel.startswith(folder + "/"):
            return folder
    return None


def violations(files, read=lambda p: p.read_text(encoding="utf-8", errors="replace")):
    found = []
    for path in files:
        folder = layer_of(path)
        if folder is None:
            continue
        own, allowed = LAYERS[folder]
        for include in INCLUDE.findall(read(path)):
            parts = include.split("/")
            if parts[0] == "twomr" and len(parts) > 2:
                if parts[1] != own and parts[1] not in allowed:
                    found.append(f"{path.relative_to(ROOT)}: includes {include}, but {folder} may use "
                                 f"only {sorted(allowed | {own})}")
            elif ".." in parts or any(include.startswith(p + "/") for p in PROGRAMS):
                found.append(f"{path.relative_to(ROOT)}: includes {include}, outside its own library")
    return found


class Layering(unittest.TestCase):
    def test_the_checker_sees_an_upward_include(self):
        fake = ROOT / "sim/ode/src/fake.cpp"
        texts = {fake: '#include "twomr/ode/integrator.hpp"\n#include "twomr/robot/robot.hpp"\n'}
        found = violations([fake], read=texts.__getitem__)
        self.assertEqual(len(found), 1)
        self.assertIn("twomr/robot/robot.hpp", found[0])

    def test_the_checker_sees_a_reach_into_another_folder(self):
        fake = ROOT / "render/src/fake.cpp"
        found = violations([fake], read={fake: '#include "../../sim/cli/options.hpp"\n'}.__getitem__)
        self.assertEqual(len(found), 1)

    def test_every_library_includes_only_the_layers_below_it(self):
        files = tracked_sources()
        self.assertTrue(any(layer_of(p) == "sim/bondgraph" for p in files), "no sources found")
        self.assertEqual(violations(files), [])


if __name__ == "__main__":
    sys.exit(unittest.main())
