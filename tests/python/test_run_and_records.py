"""maf.run, maf.validate and maf.load_run, and PythonController in experiment files."""

import json
import os
import signal
import subprocess
import sys
import threading

import numpy as np
import pandas as pd
import pytest

import maf
from conftest import SOURCE_DIR


def test_version_and_actions():
    assert maf.__version__.count(".") == 2
    assert maf.ACTIONS[4] == "STOP" and len(maf.ACTIONS) == 9


def test_run_returns_a_run_directory_that_load_run_reads(tmp_path):
    out = maf.run(SOURCE_DIR / "experiments" / "circle_around_center_fields.json", clock="virtual", duration=3,
                  seed=2, out=tmp_path / "run")
    assert out == tmp_path / "run"
    run = maf.load_run(out)
    assert isinstance(run.positions, pd.DataFrame)
    assert list(run.positions.columns) == ["time_s", "agent_id", "x", "y", "z", "action"]
    assert set(run.positions.agent_id) == {"A", "B", "C", "D", "X"}
    assert run.positions.time_s.max() == pytest.approx(2.9)
    assert isinstance(run.points_of_interest, pd.DataFrame) and len(run.points_of_interest) > 0
    assert run.config["run"]["seed"] == 2 and run.summary["reason"] == "duration reached"
    assert set(run.fields) >= {"A", "B"}
    field = run.fields["A"]
    assert isinstance(field, np.memmap) and field.dtype == np.float32 and field.shape[1:] == (84, 84)
    assert len(run.field_index["A"]) == field.shape[0]
    # the tables agree with the files read by hand
    np.testing.assert_array_equal(run.positions.x.to_numpy(), pd.read_csv(out / "positions.csv").x.to_numpy())


def test_load_run_skips_a_corrupt_field_record_with_a_warning(tmp_path):
    out = maf.run(SOURCE_DIR / "experiments" / "circle_around_center_fields.json", clock="virtual", duration=1,
                  out=tmp_path / "run")
    (out / "fields" / "B.npy").write_bytes(b"\x93NUMPY\x01\x00\x10\x00garbage!!!!!!!!")
    with pytest.warns(RuntimeWarning, match=r"B\.npy is skipped"):
        run = maf.load_run(out)  # raised ValueError, and none of the run could be read
    assert "B" not in run.fields and "A" in run.fields
    assert len(run.positions) > 0


def test_run_takes_a_dict_and_its_defaults_go_under_runs(tmp_path, circle, monkeypatch):
    monkeypatch.chdir(tmp_path)
    circle["run"] = {"name": "from_python", "clock": "virtual", "duration": 1}
    out = maf.run(circle)
    assert out.parent == tmp_path / "runs" / "from_python"
    assert (out / "positions.csv").exists()


def test_validate_and_run_report_config_errors(circle, tmp_path):
    circle["agents"][1]["class_name"] = "VirtualDrone"
    with pytest.raises(maf.ConfigError, match=r"agents\[1\]\.class_name.*VirtualDrone2D"):
        maf.validate(circle)
    with pytest.raises(maf.ConfigError, match="virtual clock needs a duration"):
        maf.run(SOURCE_DIR / "experiments" / "circle_around_center.json", clock="virtual")
    bad = tmp_path / "bad.json"
    bad.write_text('{"agents": [}')
    with pytest.raises(maf.ConfigError, match="line 1, column 13"):
        maf.run(bad)
    with pytest.raises(TypeError):
        maf.run(42)


def test_what_a_json_file_could_not_hold_is_a_config_error(circle):
    deep: dict = {}
    inner = deep
    for _ in range(100_000):  # json.dumps raised RecursionError
        inner["a"] = {}
        inner = inner["a"]
    with pytest.raises(maf.ConfigError, match="nested deeper than 64 levels"):
        maf.validate(deep)
    bad = json.loads(json.dumps(circle))
    bad["agents"][0]["params"]["config"]["delay"] = float("nan")
    with pytest.raises(maf.ConfigError, match=r"agents\[0\]\.params\.config\.delay: nan is not a JSON number"):
        maf.validate(bad)
    with pytest.raises(maf.ConfigError, match="larger than 64 MiB"):
        maf.run("/dev/zero")  # was read until MemoryError
    with pytest.raises(maf.ConfigError, match="log_level: one of trace"):
        maf.run(circle, clock="virtual", duration=1, log_level="bogus")
    for seed in (-1, 2**64, 1.5, True):
        with pytest.raises(maf.ConfigError, match="seed: an integer from 0 to 2\\*\\*64 - 1"):
            maf.run(circle, clock="virtual", duration=1, seed=seed)
    with pytest.raises(maf.ConfigError, match="seed"):
        maf.ParallelEnv(circle, seed=-1)


def test_a_python_controller_flies_its_drone(python_policy, tmp_path):
    experiment = python_policy("Square", "Greedy", side=4)
    with pytest.raises(maf.ConfigError):  # Greedy takes no `side`: the constructor's TypeError, at validate
        maf.validate(experiment)
    experiment = python_policy("Square")
    out = maf.run(experiment, clock="virtual", duration=2, out=tmp_path / "run")
    a = maf.load_run(out).positions.query("agent_id == 'A'")
    assert list(a.action[:8]) == ["FRONT"] * 5 + ["LEFT"] * 3, "5 steps (side 5) in each direction"


def test_python_controllers_by_index_with_numpy(python_policy, tmp_path):
    out = maf.run(python_policy("HillClimber", "HillClimber"), clock="virtual", duration=4, out=tmp_path / "py")
    reference = maf.run(SOURCE_DIR / "experiments" / "circle_around_center.json", clock="virtual", duration=4,
                        out=tmp_path / "cpp")
    py = maf.load_run(out).positions
    cpp = maf.load_run(reference).positions
    # the hill climber's rule in Python flies as HillClimbingController does
    for agent in ("A", "B", "C"):
        assert list(py[py.agent_id == agent].action) == list(cpp[cpp.agent_id == agent].action)
    assert len(set(py.action)) > 2
    greedy = maf.run(python_policy("Greedy"), clock="virtual", duration=1, out=tmp_path / "greedy")
    assert maf.load_run(greedy).positions.query("agent_id == 'A'").action.iloc[0] == "BACK_RIGHT", "index 0"


def test_python_controller_errors(python_policy, tmp_path):
    with pytest.raises(maf.RunError, match="policies.Failing.predict raised"):
        maf.run(python_policy("Failing"), clock="virtual", duration=1, out=tmp_path / "failing")
    log = (tmp_path / "failing" / "maf.log").read_text()
    assert "Traceback" in log and "ValueError: this policy cannot decide" in log
    with pytest.raises(maf.RunError):
        maf.run(python_policy("BadAction"), clock="virtual", duration=1, out=tmp_path / "bad_action")
    assert "returned \"UPWARDS\", which is no action" in (tmp_path / "bad_action" / "maf.log").read_text()
    with pytest.raises(maf.ConfigError, match="has no class \"Missing\""):
        maf.validate(python_policy("Missing"))
    with pytest.raises(maf.ConfigError, match="missing 1 required positional argument: 'speed'"):
        maf.validate(python_policy("NeedsArgument"))
    doc = json.loads(python_policy("Square").read_text())
    doc["agents"][0]["params"]["controller"]["params"]["config"]["module"] = "no_such_module"
    with pytest.raises(maf.ConfigError, match="No module named 'no_such_module'"):
        maf.validate(doc)


def test_the_maf_command_runs_python_controllers_too(python_policy, tmp_path):
    """The same experiment through the maf command's embedded interpreter; modules found beside the file."""
    maf_binary = os.environ.get("MAF_EXECUTABLE", str(SOURCE_DIR / "build" / "ci" / "apps" / "maf" / "maf"))
    experiment = python_policy("Square")
    done = subprocess.run([maf_binary, "run", str(experiment), "--clock", "virtual", "--duration", "2", "--out",
                           str(tmp_path / "cli")], cwd="/", capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    in_python = maf.run(experiment, clock="virtual", duration=2, out=tmp_path / "module")
    assert (tmp_path / "cli" / "positions.csv").read_text() == (in_python / "positions.csv").read_text()
    failing = subprocess.run([maf_binary, "validate", str(python_policy("Missing"))], capture_output=True, text=True,
                             timeout=60)
    assert failing.returncode == 2 and "has no class \"Missing\"" in failing.stderr


def test_ctrl_c_stops_a_run_with_its_records(tmp_path, circle):
    circle["run"] = {"name": "interrupted"}  # real time, no duration: until Ctrl-C
    script = (f"import maf, sys\n"
              f"try:\n"
              f"    maf.run({circle!r}, out={str(tmp_path / 'run')!r})\n"
              f"except KeyboardInterrupt as e:\n"
              f"    print('interrupted:', e)\n"
              f"    sys.exit(3)\n")
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=os.environ)
    positions = tmp_path / "run" / "positions.csv"
    threading.Event().wait(0.5)
    for _ in range(100):
        if positions.exists() and positions.stat().st_size > 500:
            break
        threading.Event().wait(0.1)
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=30)
    assert child.returncode == 3, stderr
    assert "records are in" in stdout
    assert "Interrupt" in maf.load_run(tmp_path / "run").summary["reason"]
