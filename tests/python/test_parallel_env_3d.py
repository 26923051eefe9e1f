"""maf.ParallelEnv over 3D drones: spaces from the drones' table of 27 actions, the Parallel API's contract, and
the reward in space."""

import copy

import numpy as np
import pytest

import maf
from conftest import experiment
from test_parallel_env import api_contract


@pytest.fixture
def circle_3d() -> dict:
    """circle_around_center_3d: five VirtualDrone3D hill climbers around points on a tilted circle."""
    return experiment("circle_around_center_3d")


def test_the_parallel_api_contract_holds_with_27_actions(circle_3d):
    with maf.ParallelEnv(circle_3d, duration=6) as env:
        assert env.dimensions == 3
        assert env.actions == maf.ACTIONS_3D and len(env.actions) == 27
        assert env.actions[13] == "STOP" and env.actions[22] == "UP"
        assert env.action_space("A").n == 27
        assert env.observation_space("A").shape == (27,)
        assert env.state_space.shape == (len(env.possible_agents), 3)
        api_contract(env)


def test_field_observations_are_cubes(circle_3d):
    with maf.ParallelEnv(circle_3d, observation="field", duration=0.5) as env:
        assert env.observation_space("A").shape == (84, 84, 84)
        obs, _ = env.reset(seed=1)
        assert obs["A"].shape == (84, 84, 84) and obs["A"].dtype == np.float32
        assert np.abs(obs["A"]).sum() > 0
        api_contract(env, cycles=5)


def test_actions_move_the_drones_in_z_and_agents_without_one_hold(circle_3d):
    with maf.ParallelEnv(circle_3d, duration=5, seed=2) as env:
        env.reset()
        before = env.state().copy()
        assert before.shape == (5, 3)
        for _ in range(5):
            env.step({"A": "UP", "B": "DOWN_FRONT"})
        after = env.state()
        assert after[0, 2] > before[0, 2] + 0.1, "UP climbs"
        assert after[1, 2] < before[1, 2] - 0.1 and after[1, 0] > before[1, 0], "DOWN_FRONT sinks and goes to +x"
        np.testing.assert_allclose(after[2:], before[2:], atol=1e-9, err_msg="the others were given STOP")
        assert env.points_of_interest.shape == (5, 3)
        assert len(env._core.arena) == 6


def test_the_reward_sees_heights(circle_3d):
    """A greedy climb on the 27 pooled values beats its opposite, and a drone that climbs away from every point
    of interest loses reward as it goes."""

    def total(policy):
        with maf.ParallelEnv(circle_3d, duration=4, seed=3) as env:
            obs, _ = env.reset()
            o = np.stack([obs[a] for a in env.possible_agents])
            earned = 0.0
            while env.agents:
                o, r, *_ = env.step(policy(o))
                earned += r.sum()
            return earned

    assert total(lambda o: np.argmax(o, axis=1)) > total(lambda o: np.argmin(o, axis=1))
    with maf.ParallelEnv(circle_3d, duration=2, seed=3, reward={"distance": 0, "crowding": 0}) as env:
        env.reset()
        climbing = [env.step({"A": "UP"})[1]["A"] for _ in range(10)]
        assert all(r < 0 for r in climbing[1:]), climbing


def test_batched_steps_take_27_actions_and_refuse_more(circle_3d):
    with maf.ParallelEnv(circle_3d, duration=2, seed=4) as env:
        env.reset()
        obs, rewards, terminations, truncations, _ = env.step(np.full(5, 26))
        assert obs.shape == (5, 27) and rewards.shape == (5,)
        with pytest.raises(ValueError, match="an action is 0 to 26"):
            env.step(np.full(5, 27))
        with pytest.raises(ValueError, match="UP_FRONT_LEFT"):
            env.step({"A": "NOWHERE"})


def test_seeded_3d_episodes_repeat(circle_3d):
    def episode():
        with maf.ParallelEnv(circle_3d, duration=2, seed=5) as env:
            env.reset()
            rng = np.random.default_rng(0)
            for _ in range(15):
                env.step(rng.integers(0, 27, size=5))
            return env.state().copy()

    np.testing.assert_array_equal(episode(), episode())


def test_2d_and_3d_drones_in_one_environment_are_refused(circle_3d):
    mixed = copy.deepcopy(circle_3d)
    mixed["agents"][4]["class_name"] = "VirtualDrone2D"
    del mixed["agents"][4]["params"]["config"]["altitude_band"]
    with pytest.raises(maf.ConfigError, match="must move in the same dimensions: .* 3D and .* 2D"):
        maf.ParallelEnv(mixed)
