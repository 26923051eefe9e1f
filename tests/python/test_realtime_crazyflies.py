"""maf.ParallelEnv over CFDrone2D agents: paced in real time, flown through the Crazyflie client against
virtual Crazyflies (UDP on loopback), landed by close()."""

import csv
import time

import numpy as np

import maf
from conftest import experiment

PORT = 19950  # apart from the ports of the C++ Crazyflie tests, which may run at the same time


def crazyflie_experiment():
    doc = experiment("circle_around_center_cf")
    for env in doc["environments"]:
        if env["class_name"] == "VirtualCrazyflies":
            env["params"]["config"]["port"] = PORT
    for k, agent in enumerate(doc["agents"]):
        agent["params"]["config"]["agent_id"] = f"udp://127.0.0.1:{PORT + k}"
    return doc


def test_a_crazyflie_swarm_steps_at_its_period_and_lands_on_close(tmp_path):
    # 11 s: each drone waits about 5 s on the ground for its estimate, then climbs for 2.75 s
    env = maf.ParallelEnv(crazyflie_experiment(), realtime=True, duration=11, out=tmp_path)
    assert len(env.possible_agents) == 5 and env.period == 0.1
    obs, _ = env.reset(seed=0)
    start = time.monotonic()
    steps = 0
    while env.agents:
        obs, rewards, terminations, truncations, _ = env.step({a: int(np.argmax(obs[a])) for a in env.agents})
        steps += 1
    elapsed = time.monotonic() - start
    assert steps == round(11 / env.period) - 2
    # paced: the steps took their periods of real time (a late step is counted, not asserted on)
    assert elapsed >= (steps - 1) * env.period
    flown = env.state().copy()
    env.close()
    with open(tmp_path / "episode-0" / "crazyflie_sim.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows, "the virtual Crazyflies recorded their true states"
    last = {row["uri"]: row for row in rows}  # each Crazyflie's last true state
    assert len(last) == 5
    heights = [float(r["z"]) for r in last.values()]
    assert max(float(r["z"]) for r in rows) > 0.4, "they took off"
    assert all(z < 0.1 for z in heights), f"landed after close(): {heights}"
    moved = np.linalg.norm(flown - np.array([[-1, 1], [0, 1], [0, 0], [-1, 0], [-0.5, 0.5]]), axis=1)
    assert moved.max() > 0.1, "the actions moved the drones"
