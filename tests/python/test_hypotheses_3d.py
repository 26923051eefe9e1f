"""The paper's three hypotheses in 3D, judged from the records with pandas: circle_around_center_3d flown by
hill climbers (points of interest on a tilted circle), and what 3D drones do beside 2D ones."""

import copy
import json
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

from conftest import SOURCE_DIR, experiment

MAF = os.environ.get("MAF_EXECUTABLE", "maf")


def run(doc, out, duration):
    path = out.with_suffix(".json")
    path.write_text(json.dumps(doc))
    # From the source folder: a DQNController's model path is relative to the working directory.
    subprocess.run([MAF, "run", str(path), "--clock", "virtual", "--duration", str(duration), "--out", str(out)],
                   check=True, capture_output=True, text=True, timeout=300, cwd=SOURCE_DIR)
    return pd.read_csv(out / "positions.csv"), pd.read_csv(out / "points_of_interest.csv")


def min_pair_distance(positions):
    best = np.inf
    for _, g in positions.groupby("time_s"):
        x = g[["x", "y", "z"]].to_numpy()
        d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        best = min(best, d.min())
    return best


@pytest.mark.parametrize("name, followers, climbs", [("circle_around_center_3d", "ABCD", True),
                                                     ("circle_around_center_3d_dqn", "ABCD", True),
                                                     ("helix_3d", "ABCDEF", False)])
def test_the_3d_experiments_hold_the_three_hypotheses_and_repeat_byte_for_byte(tmp_path, name, followers, climbs):
    """circle_around_center_3d: points on a tilted circle, turning in its plane, flown by hill climbers and by the
    shipped 3D DQN model (27 actions); helix_3d: six points on one turn of a helix from 0.4 to 1.4 m, turning about
    its axis (so that the helix rises like a screw)."""
    doc = experiment(name)
    positions, points = run(doc, tmp_path / "first", 150)
    assert len(set(positions.agent_id)) == len(doc["agents"]) and positions.time_s.max() > 149
    assert list(points.columns) == ["time_s", "index", "x", "y", "z"], "a 3D world's points carry z"
    # Collision avoidance, in 3D.
    assert min_pair_distance(positions) >= 0.3
    # Boundary limits: inside the box, floor and ceiling included, and the drones' altitude band.
    box = doc["environments"][0]["params"]["config"]["space_limit"]
    for axis in "xyz":
        assert positions[axis].between(box[f"{axis}_min"], box[f"{axis}_max"]).all(), axis
    assert positions.z.between(0.2, 1.8).all()
    # Gradient following: the drones that start on the points of interest stay near them, moving in 3D.
    both = positions.merge(points, on="time_s", suffixes=("", "_poi"))
    both["d"] = np.sqrt((both.x - both.x_poi) ** 2 + (both.y - both.y_poi) ** 2 + (both.z - both.z_poi) ** 2)
    nearest = both.groupby(["time_s", "agent_id"]).d.min().groupby("agent_id").mean()
    for agent in followers:
        assert nearest[agent] <= 0.3, nearest
        mine = positions[positions.agent_id == agent]
        if climbs:  # its point rises and sinks on the tilted circle, and it with the point
            assert mine.z.max() - mine.z.min() > 0.05, f"{agent}'s height: {mine.z.min()} to {mine.z.max()}"
    # The actions are the 3D table's names: those of a climber include UP and DOWN moves.
    if climbs:
        assert positions.action.str.startswith(("UP", "DOWN")).any()
    # Reproducible.
    run(doc, tmp_path / "second", 150)
    for record in ("positions.csv", "points_of_interest.csv"):
        assert (tmp_path / "first" / record).read_bytes() == (tmp_path / "second" / record).read_bytes(), record


def drone(cls, agent_id, start, controller):
    return {"class_name": cls, "params": {"config": {"agent_id": agent_id, "initial_position": start},
                                          "controller": controller}}


def test_2d_and_3d_drones_share_a_run_and_a_3d_drone_keeps_to_its_altitude_band(tmp_path):
    doc = experiment("circle_around_center_3d")
    climber = {"class_name": "HillClimbingController"}
    doc["agents"] = [
        # The 3D climber starts beside the 2D drone, at its height, with nothing else in view: it perceives the
        # 2D drone (else its field is flat and it stops) and moves away.
        drone("VirtualDrone3D", "three", {"x": 1.0, "y": -0.5, "z": 0.55}, climber),
        drone("VirtualDrone2D", "flat", {"x": 1.1, "y": -0.5, "z": 0},
              {"class_name": "GoToPointController", "params": {"config": {"target_position": {"x": 1.1, "y": -0.5}}}}),
        # A 3D go-to-point for a target far above: it rises to the band's top and no farther.
        drone("VirtualDrone3D", "riser", {"x": -2.0, "y": -0.5, "z": 0.5},
              {"class_name": "GoToPointController", "params": {"config": {"target_position": {"x": -2.0, "y": -0.5, "z": 5}}}}),
    ]
    doc["agents"][2]["params"]["config"]["altitude_band"] = {"min": 0.3, "max": 1.2}
    positions, _ = run(doc, tmp_path / "mixed", 10)
    by = {a: g for a, g in positions.groupby("agent_id")}
    assert (by["flat"].z == 0.55).all(), "a 2D drone flies at its default height"
    assert by["riser"].z.max() == pytest.approx(1.2) and (by["riser"].z <= 1.2).all()
    assert (by["riser"].action.iloc[:5] == "UP").all()
    three = by["three"]
    first, last = three.iloc[0], three.iloc[-1]
    assert (three.action.iloc[:5] != "STOP").any(), "its first step is STOP (a zero field), its next ones not"
    assert np.hypot(last.x - 1.1, last.y + 0.5) > np.hypot(first.x - 1.1, first.y + 0.5) + 0.1


def test_a_3d_drones_recorded_fields_are_cubes_that_numpy_reads_and_maf_plot_draws_the_run(tmp_path):
    doc = experiment("circle_around_center_3d")
    doc["agents"][4]["params"]["config"].update({"record_field": True, "publish_field": True})
    doc["log_handlers"].append({"class_name": "FieldStateLogger", "params": {"config": {"agent_id": "X"}}})
    out = tmp_path / "fields"
    run(doc, out, 1)
    cubes = np.load(out / "fields" / "X.npy")
    assert cubes.shape[1:] == (84, 84, 84) and cubes.shape[0] >= 9 and cubes.dtype == np.float32
    import maf  # the package reads the same records
    loaded = maf.load_run(out)
    assert loaded.fields["X"].shape == cubes.shape and "z" in loaded.points_of_interest.columns
    index = pd.read_csv(out / "fields" / "X.csv")
    assert len(index) == cubes.shape[0]
    # X sits on the central point of interest: its field peaks in the cube's central block (28 to 55 on every
    # axis), above the zero of empty space.
    last = cubes[-1]
    peak = np.unravel_index(np.argmax(last), last.shape)
    assert all(28 <= i <= 55 for i in peak) and last.max() > 0.5, (peak, last.max())
    plot = subprocess.run([MAF, "plot", str(out), "--out", str(tmp_path / "plots")], capture_output=True, text=True)
    assert plot.returncode == 0, plot.stderr
    assert (tmp_path / "plots" / "trajectories.png").stat().st_size > 1000
    assert (tmp_path / "plots" / "fields_X.png").stat().st_size > 1000, "the central planes of X's cubes"


def test_maf_plot_draws_a_3d_run_in_four_views_and_a_2d_run_as_before(tmp_path):
    run(experiment("circle_around_center_3d"), tmp_path / "three", 20)
    plots = subprocess.run([MAF, "plot", str(tmp_path / "three"), "--out", str(tmp_path / "p3")], capture_output=True,
                           text=True, check=True)
    assert "trajectories_3d.png" in plots.stdout
    from matplotlib import image  # Debian's python3-matplotlib reads PNG
    picture = image.imread(tmp_path / "p3" / "trajectories_3d.png")
    assert picture.shape[:2] == (900, 1200)
    # Four views with the drones' colours: far from a blank page in each quarter.
    for rows in (slice(60, 440), slice(480, 880)):
        for cols in (slice(40, 590), slice(620, 1180)):
            quarter = picture[rows, cols, :3]
            assert (quarter.std(axis=2) > 0.1).mean() > 0.001, "coloured paths in every view"
    run(experiment("circle_around_center"), tmp_path / "flat", 5)
    subprocess.run([MAF, "plot", str(tmp_path / "flat"), "--out", str(tmp_path / "p2")], check=True, capture_output=True)
    assert not (tmp_path / "p2" / "trajectories_3d.png").exists()
