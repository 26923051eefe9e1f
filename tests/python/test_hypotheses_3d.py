"""The paper's three hypotheses in 3D, judged from the records with pandas: circle_around_center_3d flown by
hill climbers (points of interest on a tilted circle), and what 3D drones do beside 2D ones."""

import copy
import json
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

from conftest import experiment

MAF = os.environ.get("MAF_EXECUTABLE", "maf")


def run(doc, out, duration):
    path = out.with_suffix(".json")
    path.write_text(json.dumps(doc))
    subprocess.run([MAF, "run", str(path), "--clock", "virtual", "--duration", str(duration), "--out", str(out)],
                   check=True, capture_output=True, text=True, timeout=300)
    return pd.read_csv(out / "positions.csv"), pd.read_csv(out / "points_of_interest.csv")


def min_pair_distance(positions):
    best = np.inf
    for _, g in positions.groupby("time_s"):
        x = g[["x", "y", "z"]].to_numpy()
        d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        best = min(best, d.min())
    return best


def test_circle_around_center_3d_holds_the_three_hypotheses_and_repeats_byte_for_byte(tmp_path):
    doc = experiment("circle_around_center_3d")
    positions, points = run(doc, tmp_path / "first", 150)
    assert set(positions.agent_id) == {"A", "B", "C", "D", "X"} and positions.time_s.max() > 149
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
    for agent in "ABCD":
        assert nearest[agent] <= 0.3, nearest
        mine = positions[positions.agent_id == agent]
        assert mine.z.max() - mine.z.min() > 0.05, f"{agent} never changed height"
    # The actions are the 3D table's names.
    assert positions.action.str.startswith(("UP", "DOWN")).any()
    # Reproducible.
    run(doc, tmp_path / "second", 150)
    for name in ("positions.csv", "points_of_interest.csv"):
        assert (tmp_path / "first" / name).read_bytes() == (tmp_path / "second" / name).read_bytes(), name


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
