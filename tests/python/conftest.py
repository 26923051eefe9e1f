"""Shared fixtures of the Python tests: the repository's experiments, and small experiments made from them."""

import copy
import json
import os
import pathlib

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("MAF_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


def experiment(name: str) -> dict:
    return json.loads((SOURCE_DIR / "experiments" / f"{name}.json").read_text())


@pytest.fixture
def circle() -> dict:
    """circle_around_center: five drones (one a keyboard agent) and a rotating field environment."""
    return experiment("circle_around_center")


@pytest.fixture
def swarm():
    """A swarm of `n` hill climbers over a square arena with points of interest (swarm_10k, scaled)."""

    def make(n: int, record: bool = False) -> dict:
        side = (n / 2) ** 0.5
        area = {"x_min": -side / 2, "x_max": side / 2, "y_min": -side / 2, "y_max": side / 2}
        return {
            "run": {"name": f"swarm_{n}"},
            "environments": [{"class_name": "FieldModulationEnvironment", "params": {"config": {
                "space_limit": area, "modulations": {"uniform": {"count": max(1, n // 2), **area}}}}}],
            "agents": [{"class_name": "VirtualDrone2D", "count": n, "params": {
                "config": {"agent_id": "d{i}", "record_field": record, "publish_field": False,
                           "initial_position": {"uniform": area}},
                "controller": {"class_name": "HillClimbingController"}}}],
        }

    return make


@pytest.fixture
def python_policy(tmp_path):
    """An experiment folder with policies.py beside a copy of circle_around_center whose first drones fly
    `classes` (module policies)."""

    def make(*classes: str, **kwargs) -> pathlib.Path:
        (tmp_path / "policies.py").write_text((pathlib.Path(__file__).parent / "policies.py").read_text())
        doc = copy.deepcopy(experiment("circle_around_center"))
        for agent, cls in zip(doc["agents"], classes):
            agent["params"]["controller"] = {"class_name": "PythonController", "params": {
                "config": {"module": "policies", "class": cls, **kwargs}}}
        file = tmp_path / "python_policies.json"
        file.write_text(json.dumps(doc))
        return file

    return make
