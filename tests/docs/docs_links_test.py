#!/usr/bin/env python3
"""Every reference in the repository stays inside it, and every Markdown file cited exists.

A user who clones the repository must find every document a file points to: so no tracked file
may name a place outside the repository (the machine's /work tree, a folder beside the repository, the old
specification copies), no relative path may climb out of the repository's root, and every cited
`*.md` (`docs/model.md`, `docs/protocol.md "Errors"`, a Markdown link) must exist, either next to
the citing file or from the repository's root.

Run from anywhere: `python3 tests/docs/docs_links_test.py` (ctest: `docs.links`). The root is
TWOMR_SOURCE_DIR if set, else two folders up from this file.
"""

import os
import re
import subprocess
import sys
import unittest
from pathlib import Path

ROOT = Path(os.environ.get("TWOMR_SOURCE_DIR", Path(__file__).resolve().parents[2])).resolve()
SELF = Path(__file__).resolve()

# Places outside the repository that files used to point at. Written in pieces so that this file
# does not contain them itself.
FORBIDDEN = [
    ("/" + "work/", "an absolute path on the development machine"),
    ("shared" + "/spec", "the specification copies outside the repository"),
    (".." + "/shared", "a folder beside the repository"),
]

# A Markdown file name, alone or with a path, not glued to a longer token (a URL, another path).
MD_PATH = re.compile(r"(?<![\w./:~-])((?:\.\.?/)*(?:[\w.-]+/)*[\w-][\w.-]*\.md)(?![\w/-])")
# A relative path that climbs: ../x, ../../x.
CLIMBING = re.compile(r"(?<![\w./-])((?:\.\./)+[\w.-][\w./-]*)")
# Markdown links and images, [text](target), in Markdown files (in code, `[&](double x)` is a lambda).
LINK = re.compile(r"\]\(([^)\s]+)\)")
URL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def tracked_files(root):
    """The files git tracks under root, or every file outside build and cache folders."""
    try:
        out = subprocess.run(["git", "-C", str(root), "ls-files", "-z"], check=True,
                             capture_output=True).stdout
        names = [n for n in out.decode("utf-8").split("\0") if n]
        if names:
            return [root / n for n in names]
    except (OSError, subprocess.CalledProcessError):
        pass
    skip = re.compile(r"^(build.*|\.git|__pycache__|out)$")
    files = []
    for folder, dirs, names in os.walk(root):
        dirs[:] = [d for d in dirs if not skip.match(d)]
        files.extend(Path(folder) / n for n in names)
    return files


def read_text(path):
    """The file's text, or None for binary files (NUL bytes, not UTF-8)."""
    data = path.read_bytes()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def inside(root, path):
    try:
        path.resolve().relative_to(root)
        return True
    except ValueError:
        return False


def check_text(root, path, text):
    """Problems of one file's text, as 'file:line: what' strings."""
    problems = []
    rel = path.relative_to(root) if inside(root, path) else path
    folder = path.parent
    for number, line in enumerate(text.splitlines(), 1):
        where = f"{rel}:{number}"
        for needle, what in FORBIDDEN:
            if needle in line:
                problems.append(f"{where}: points outside the repository ({what}): {line.strip()}")
        for match in CLIMBING.finditer(line):
            target = match.group(1).rstrip(".,;:)")
            if not inside(root, folder / target):
                problems.append(f"{where}: '{target}' climbs out of the repository")
        for match in (LINK.finditer(line) if path.suffix == ".md" else ()):
            target = match.group(1).split("#", 1)[0]
            if not target or URL.match(target):
                continue
            candidate = folder / target
            if not inside(root, candidate):
                problems.append(f"{where}: link '{target}' leads out of the repository")
            elif not candidate.exists():
                problems.append(f"{where}: link '{target}' names no file")
        for match in MD_PATH.finditer(line):
            cited = match.group(1)
            candidates = [folder / cited, root / cited]
            if not any(inside(root, c) for c in candidates):
                problems.append(f"{where}: '{cited}' leads out of the repository")
            elif not any(inside(root, c) and c.is_file() for c in candidates):
                problems.append(f"{where}: '{cited}' is cited but no such file exists "
                                f"(next to {rel.name} or from the repository's root)")
    return problems


class CheckerFindsWhatItMust(unittest.TestCase):
    """The checker itself, on made-up text: each kind of bad reference is reported."""

    def problems(self, text, name="sim/robot/src/x.cpp"):
        return check_text(ROOT, ROOT / name, text)

    def test_outside_places_are_reported(self):
        self.assertTrue(self.problems("// see " + ".." + "/shared/" + "spec/model.md"))
        self.assertTrue(self.problems("git clone " + "/" + "work/main /tmp/x"))

    def test_a_climbing_path_is_reported(self):
        self.assertTrue(self.problems("// see ../../../../../../etc/passwd"))
        self.assertFalse(self.problems("// see ../include/twomr/robot/robot.hpp"))

    def test_a_missing_document_is_reported(self):
        self.assertTrue(self.problems('// docs/no-such-page.md "Errors"'))
        self.assertTrue(self.problems("// the spec, model.md section 4"))
        self.assertTrue(self.problems("[the notes](no-such-notes.md)", name="docs/x.md"))

    def test_existing_documents_pass(self):
        self.assertEqual(self.problems('// docs/model.md "Geometry", docs/protocol.md "Errors"'), [])
        self.assertEqual(self.problems("see model.md and [the format](bondgraph-format.md#states)",
                                       name="docs/x.md"), [])
        self.assertEqual(self.problems("https://example.org/README.md"), [])


class RepositoryReferences(unittest.TestCase):
    def test_the_repository_has_its_references(self):
        for name in ("README.md", "docs/model.md", "docs/protocol.md"):
            self.assertTrue((ROOT / name).is_file(), name)

    def test_no_tracked_file_points_outside_or_to_a_missing_document(self):
        files = [f for f in tracked_files(ROOT) if f.resolve() != SELF and f.is_file()]
        self.assertGreater(len(files), 50, f"found only {len(files)} files under {ROOT}")
        problems = []
        for path in files:
            text = read_text(path)
            if text is not None:
                problems.extend(check_text(ROOT, path, text))
        self.assertEqual(problems, [], "\n" + "\n".join(problems))


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1] + ["-v"] + sys.argv[1:])
