"""maf.ParallelEnv with continuous actions (docs/continuous-actions.md): Box spaces bounded by the drones'
max_vel, the Parallel API's contract, the batched (N, d) form, clipping and refusals, and what the drones fly."""

import copy

import numpy as np
import pytest

import maf
from conftest import experiment
from test_parallel_env import api_contract


def test_the_parallel_api_contract_holds_with_velocity_and_polar_actions(circle):
    for kind in ("velocity", "polar"):
        with maf.ParallelEnv(circle, duration=6, actions=kind) as env:
            space = env.action_space("A")
            assert space.shape == (2,) and space.dtype == np.float32
            assert env.action_space("A") is space
            if kind == "velocity":
                assert np.allclose(space.low, -0.35) and np.allclose(space.high, 0.35)
            else:
                assert np.allclose(space.low, [0, -np.pi]) and np.allclose(space.high, [0.35, np.pi])
            api_contract(env, cycles=100)


def test_3d_drones_take_three_components(circle):
    with maf.ParallelEnv(experiment("circle_around_center_3d"), duration=2, actions="polar") as env:
        space = env.action_space("A")
        assert space.shape == (3,)
        assert np.allclose(space.high, [0.35, np.pi, np.pi / 2])
        env.reset(seed=0)
        before = env.state().copy()
        # Straight up at full speed: only z changes, by max_vel per second.
        env.step(np.tile([0.35, 0.0, np.pi / 2], (len(env.possible_agents), 1)))
        moved = env.state() - before
        assert np.allclose(moved[:, :2], 0, atol=1e-9)
        assert np.allclose(moved[:, 2], 0.35 * env.period, atol=1e-9)


def test_a_velocity_moves_each_drone_by_velocity_times_period_and_clipping_bounds_it(circle):
    with maf.ParallelEnv(circle, duration=5, actions="velocity") as env:
        env.reset(seed=0)
        n = len(env.possible_agents)
        asked = np.zeros((n, 2))
        asked[:, 0] = np.linspace(-0.3, 0.3, n)
        asked[0] = [5.0, -5.0]  # outside the Box: clipped to (0.35, -0.35), then the drone clamps |v| to 0.35
        before = env.state().copy()
        env.step(asked)
        moved = (env.state() - before) / env.period
        assert np.allclose(moved[1:, 0], asked[1:, 0], atol=1e-9)
        assert np.allclose(moved[1:, 1], 0, atol=1e-9)
        assert np.isclose(np.hypot(*moved[0]), 0.35, atol=1e-9)
        assert np.allclose(moved[0] / np.hypot(*moved[0]), [2 ** -0.5, -(2 ** -0.5)], atol=1e-9)


def test_polar_actions_wrap_the_heading_and_clip_the_speed(circle):
    def flown(action):
        with maf.ParallelEnv(circle, duration=2, actions="polar") as env:
            env.reset(seed=3)
            before = env.state().copy()
            env.step({a: np.asarray(action) for a in env.agents})
            return (env.state() - before) / env.period

    quarter = flown([0.2, np.pi / 2])
    assert np.allclose(quarter[:, 0], 0, atol=1e-9) and np.allclose(quarter[:, 1], 0.2, atol=1e-9)
    assert np.allclose(flown([0.2, np.pi / 2 + 2 * np.pi]), quarter, atol=1e-9), "a heading is wrapped"
    assert np.allclose(np.hypot(*flown([9.0, 0.3]).T), 0.35, atol=1e-9), "a speed is clipped to max_vel"


def test_the_batched_form_equals_the_dict_form(swarm):
    doc = swarm(30)

    def rollout(batched):
        with maf.ParallelEnv(doc, duration=3, seed=4, actions="velocity") as env:
            env.reset()
            rng = np.random.default_rng(1)
            rewards = []
            while env.agents:
                a = rng.uniform(-0.4, 0.4, (len(env.possible_agents), 2))
                if batched:
                    rewards.append(env.step(a)[1].copy())
                else:
                    r = env.step({agent: a[i] for i, agent in enumerate(env.possible_agents) if agent in env.agents})[1]
                    rewards.append(np.array([r.get(agent, 0.0) for agent in env.possible_agents]))
            return np.array(rewards), env.state().copy()

    assert all(np.array_equal(x, y) for x, y in zip(rollout(True), rollout(False)))


def test_wrong_continuous_actions_say_what_is_wrong(circle):
    with maf.ParallelEnv(circle, duration=2, actions="velocity") as env:
        env.reset(seed=0)
        n = len(env.possible_agents)
        with pytest.raises(ValueError, match="finite"):
            env.step(np.full((n, 2), np.nan))
        with pytest.raises(ValueError, match=r"shape \(5, 2\)"):
            env.step(np.zeros((n, 3)))
        with pytest.raises(ValueError, match="2 numbers"):
            env.step({"A": 0.1})
        with pytest.raises(TypeError, match="float array"):
            env.step(np.array([["a", "b"]] * n))
    with pytest.raises(ValueError, match="velocity"):
        maf.ParallelEnv(circle, actions="speed")


def test_the_records_hold_the_commanded_velocities(circle, tmp_path):
    with maf.ParallelEnv(circle, duration=2, actions="velocity", out=tmp_path) as env:
        env.reset(seed=0)
        while env.agents:
            env.step(np.tile([0.1, -0.2], (len(env.possible_agents), 1)))
    run = maf.load_run(tmp_path / "episode-0")
    v = run.velocities
    assert len(v) > 0 and set(v.agent_id) == set(env.possible_agents)
    assert np.allclose(v.vx, 0.1) and np.allclose(v.vy, -0.2) and np.allclose(v.vz, 0)


def test_max_accel_limits_the_change_of_a_commanded_velocity(circle):
    doc = copy.deepcopy(circle)
    for agent in doc["agents"]:
        agent["params"]["config"]["max_accel"] = 1.0
    with maf.ParallelEnv(doc, duration=2, actions="velocity") as env:
        env.reset(seed=0)
        before = env.state().copy()
        env.step(np.tile([0.35, 0.0], (len(env.possible_agents), 1)))
        speed = (env.state() - before)[:, 0] / env.period
        assert np.allclose(speed, 1.0 * env.period, atol=1e-9), "one step reaches max_accel x period"
