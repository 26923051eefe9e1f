"""The Python examples that docs/python.md shows run, and say what the docs say."""

import json
import os
import subprocess
import sys

from conftest import SOURCE_DIR


def test_the_linear_q_example_learns_to_beat_random_actions():
    done = subprocess.run([sys.executable, str(SOURCE_DIR / "examples" / "python" / "linear_q.py"), "--episodes", "30"],
                          capture_output=True, text=True, timeout=120, env=os.environ)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["learned_return"] > result["random_return"]


def test_the_plotting_example_reads_a_run_with_pandas_and_writes_a_png(tmp_path):
    out = tmp_path / "paths.png"
    done = subprocess.run([sys.executable, str(SOURCE_DIR / "examples" / "python" / "plot_run.py"), "--out", str(out),
                           "--duration", "5"], capture_output=True, text=True, timeout=120, env=os.environ,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert "5 drones" in done.stdout
