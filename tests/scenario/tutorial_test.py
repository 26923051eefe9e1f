"""Runs docs/tutorial.md as a reader would, in an empty folder, and checks that it prints what it says.

The page's fenced blocks, in order:
- a block whose info string names a file (```json arena.json, ```python analyse.py) is written to that file;
- a ```sh block is run by bash (set -e), with the build's maf on PATH and its Python package on PYTHONPATH;
- a ```text block right after a ```sh block is what it prints: every line must match a line of the output,
  in order, `...` standing for anything (times, run folders, figures that differ between machines);
- a ```sh no-test block (installing, changing folders) is shown to the reader only.
Usage: tutorial_test.py BUILD_DIR SOURCE_DIR WORK_DIR
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path


def blocks(page: str):
    """(info string, text) of each fenced block of `page`."""
    for m in re.finditer(r"^```([^\n]*)\n(.*?)^```$", page, re.M | re.S):
        yield m.group(1).strip(), m.group(2)


def matches(expected: str, lines: list) -> int:
    """The index of the first of `lines` that `expected` (with `...` as a wildcard) matches whole, or -1."""
    pattern = re.compile(".*".join(re.escape(part) for part in expected.split("...")))
    for i, line in enumerate(lines):
        if pattern.fullmatch(line.rstrip()):
            return i
    return -1


def main() -> int:
    build, source, work = (Path(a).resolve() for a in sys.argv[1:4])
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    env = dict(os.environ)
    env["PATH"] = f"{build / 'apps' / 'maf'}:/usr/bin:/bin"
    env["PYTHONPATH"] = str(build / "python")
    env["MPLBACKEND"] = "Agg"
    page = (source / "docs" / "tutorial.md").read_text()
    output = None  # of the last sh block, until a text block checks it
    ran = 0
    for info, text in blocks(page):
        words = info.split()
        if len(words) == 2 and words[0] in ("json", "python"):
            (work / words[1]).write_text(text)
        elif words == ["sh"]:
            print(f"$ {text.strip()}", flush=True)
            done = subprocess.run(["bash", "-e", "-c", text], cwd=work, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, timeout=300)
            print(done.stdout, flush=True)
            if done.returncode != 0:
                print(f"FAIL: the tutorial's commands exited {done.returncode}:\n{text}", file=sys.stderr)
                return 1
            output = done.stdout.splitlines()
            ran += 1
        elif words == ["text"]:
            if output is None:
                print(f"FAIL: an output block follows no command:\n{text}", file=sys.stderr)
                return 1
            rest = output
            for expected in (line for line in text.splitlines() if line.strip()):
                i = matches(expected, rest)
                if i < 0:
                    print(f"FAIL: the tutorial says its command prints\n  {expected}\nbut it printed (from there on):\n"
                          + "\n".join(rest), file=sys.stderr)
                    return 1
                rest = rest[i + 1:]
            output = None
    if ran < 8:
        print(f"FAIL: only {ran} command blocks ran: is the page's format still the one this test reads?",
              file=sys.stderr)
        return 1
    print(f"the tutorial's {ran} command blocks printed what it says")
    return 0


if __name__ == "__main__":
    sys.exit(main())
