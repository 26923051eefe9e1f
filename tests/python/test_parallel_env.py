"""maf.ParallelEnv against the Parallel API's contract, written after PettingZoo's parallel_api_test and
parallel_seed_test (pettingzoo itself cannot be installed here), and its own promises."""

import threading

import numpy as np
import pytest

import maf


def api_contract(env, cycles=400):
    """The checks of PettingZoo's parallel_api_test, as assertions (its warnings are errors here)."""
    env.reset(seed=0, options={"options": 1})
    for _ in range(2):
        obs, infos = env.reset()
        assert isinstance(obs, dict) and isinstance(infos, dict)
        assert set(env.agents) == set(obs) == set(infos)
        live = set(env.agents)
        finished = set()
        for _ in range(cycles):
            actions = {a: env.action_space(a).sample() for a in env.agents}
            obs, rewards, terminations, truncations, infos = env.step(actions)
            for d in (obs, rewards, terminations, truncations, infos):
                assert isinstance(d, dict)
                assert set(d) == live, "every live agent, and only those, is in every dict"
            for agent in env.agents:
                assert agent not in finished, "an agent cannot be revived once done"
                assert env.observation_space(agent) is env.observation_space(agent)
                assert env.action_space(agent) is env.action_space(agent)
                assert env.observation_space(agent).contains(obs[agent])
            assert set(env.agents) <= set(env.possible_agents)
            finished |= {a for a in live if terminations[a] or truncations[a]}
            live -= {a for a in live if terminations[a] or truncations[a]}
            assert set(env.agents) == live
            if not live:
                assert finished == set(env.possible_agents)
                break
        assert not env.agents, "the episode ends within its duration"


def test_the_parallel_api_contract_holds(circle):
    with maf.ParallelEnv(circle, duration=8) as env:
        assert env.possible_agents == ["A", "B", "C", "D", "X"]
        assert env.action_space("A").n == 9
        assert env.observation_space("A").shape == (9,)
        assert env.observation_space("A").dtype == np.float32
        api_contract(env)


def test_field_observations_are_84_by_84(circle):
    with maf.ParallelEnv(circle, observation="field", duration=1) as env:
        obs, _ = env.reset(seed=3)
        assert obs["A"].shape == (84, 84) and obs["A"].dtype == np.float32
        assert np.abs(obs["A"]).sum() > 0, "the first observation already shows neighbours and the environment"
        api_contract(env, cycles=20)


def rollout(env, seed, policy_seed, steps=60):
    rng = np.random.default_rng(policy_seed)
    obs, _ = env.reset(seed=seed)
    trace = [np.stack([obs[a] for a in env.possible_agents])]
    rewards = []
    for _ in range(steps):
        if not env.agents:
            break
        obs, r, *_ = env.step({a: int(rng.integers(9)) for a in env.agents})
        trace.append(np.stack([obs[a] for a in sorted(obs)]))
        rewards.append([r[a] for a in sorted(r)])
    return trace, rewards, env.state().copy()


def test_seeded_resets_reproduce_and_seeds_differ(swarm):
    with maf.ParallelEnv(swarm(40), duration=10) as env:
        first = rollout(env, seed=7, policy_seed=1)
        again = rollout(env, seed=7, policy_seed=1)
        other = rollout(env, seed=8, policy_seed=1)
    for a, b in zip(first[0], again[0]):
        np.testing.assert_array_equal(a, b)
    assert first[1] == again[1]
    np.testing.assert_array_equal(first[2], again[2])
    assert not np.array_equal(first[2], other[2]), "another seed places the drones elsewhere"


def test_two_environments_with_one_seed_agree(swarm):
    with maf.ParallelEnv(swarm(20), duration=5, seed=11) as a, maf.ParallelEnv(swarm(20), duration=5, seed=11) as b:
        np.testing.assert_array_equal(rollout(a, None, 2)[2], rollout(b, None, 2)[2])


def test_reset_without_a_seed_takes_the_next_episode(swarm):
    with maf.ParallelEnv(swarm(20), duration=2, seed=5) as env:
        env.reset()
        start_5 = env.state().copy()
        env.reset()
        start_6 = env.state().copy()
        env.reset(seed=5)
        np.testing.assert_array_equal(env.state(), start_5)
        assert not np.array_equal(start_5, start_6)


def test_random_rollouts_end_by_truncation_at_the_duration(circle):
    with maf.ParallelEnv(circle, duration=3) as env:
        env.reset(seed=1)
        steps = 0
        truncated = False
        while env.agents:
            _, rewards, terminations, truncations, _ = env.step({a: env.action_space(a).sample() for a in env.agents})
            assert all(np.isfinite(list(rewards.values())))
            truncated = any(truncations.values())
            steps += 1
        assert truncated
        # two holding ticks at reset, then one per step, up to the last tick before 3 s
        assert steps == round(3 / env.period) - 2
        assert env.time == pytest.approx(3 - env.period)


def test_an_agent_that_leaves_the_arena_is_terminated(circle):
    with maf.ParallelEnv(circle, duration=30) as env:
        obs, _ = env.reset(seed=0)
        done_at = None
        for step in range(200):
            obs, rewards, terminations, truncations, _ = env.step({a: "FRONT" if a == "A" else "STOP"
                                                                   for a in env.agents})
            if "A" in terminations and terminations["A"]:
                done_at = step
                assert rewards["A"] < 0, "leaving the arena costs"
                break
        assert done_at is not None, "A flew out through the front wall"
        assert "A" not in env.agents and "B" in env.agents
        x, _ = env.state()[env.possible_agents.index("A")]
        assert x > env._core.arena[1]
        _, rewards, *_ = env.step({a: "STOP" for a in env.agents})
        assert "A" not in rewards


def test_approaching_the_points_of_interest_earns_more_than_fleeing(swarm):
    """The reward says what the paper's hypotheses say: a greedy climb beats its opposite."""

    def total(policy):
        with maf.ParallelEnv(swarm(30), duration=6, seed=4) as env:
            obs, _ = env.reset()
            o = np.stack([obs[a] for a in env.possible_agents])
            earned = 0.0
            while env.agents:
                o, r, *_ = env.step(policy(o))
                earned += r.sum()
            return earned

    greedy = total(lambda o: np.argmax(o, axis=1))
    fleeing = total(lambda o: np.argmin(o, axis=1))
    assert greedy > fleeing


def test_the_batched_form_equals_the_dict_form(swarm):
    doc = swarm(50)
    rng = np.random.default_rng(3)
    actions = rng.integers(0, 9, size=(40, 50))
    with maf.ParallelEnv(doc, duration=5, seed=2) as env:
        env.reset()
        dict_trace = []
        for a in actions:
            dict_trace.append(env.step(dict(zip(env.possible_agents, a.tolist())))[:3])
            if not env.agents:
                break
        env.reset(seed=2)
        index = {agent: i for i, agent in enumerate(env.possible_agents)}
        compared = 0
        for a, (o_dict, r_dict, te_dict) in zip(actions, dict_trace):
            o, r, te, tr, infos = env.step(a)
            assert o.shape == (50, 9) and r.shape == (50,) and te.shape == (50,) and tr.shape == (50,)
            for agent in o_dict:
                np.testing.assert_array_equal(o[index[agent]], o_dict[agent])
                assert r[index[agent]] == pytest.approx(r_dict[agent])
                assert te[index[agent]] == te_dict[agent]
                compared += 1
        assert compared > 1000


def test_batched_observations_are_not_copies(swarm):
    with maf.ParallelEnv(swarm(10), duration=2) as env:
        obs, _ = env.reset(seed=1)
        assert obs["d0"].base is not None, "a view into the step's array"
        o, *_ = env.step(np.zeros(10, dtype=np.int64))
        assert o.flags["C_CONTIGUOUS"] and o.base is not None, "the array owns the runtime's buffer"


def test_threads_that_step_and_reset_one_env_take_turns(swarm):
    stop = np.full(20, maf.env.STOP, dtype=np.int64)
    with maf.ParallelEnv(swarm(20), duration=60, seed=1) as env:
        env.reset()
        errors = []

        def steps():
            try:
                for _ in range(60):
                    env.step(stop)
                    env.state()
            except Exception as e:  # noqa: BLE001 - reported by the assertion below
                errors.append(e)

        def resets():
            try:
                for seed in range(6):
                    env.reset(seed=seed)
            except Exception as e:  # noqa: BLE001
                errors.append(e)

        threads = [threading.Thread(target=steps) for _ in range(2)] + [threading.Thread(target=resets)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=120)
        assert not any(t.is_alive() for t in threads), "a thread is stuck: deadlock"
        assert not errors, errors
        o, r, te, tr, _ = env.step(stop)
        assert o.shape == (20, 9) and not te.any()


def test_state_render_and_spaces(circle):
    with maf.ParallelEnv(circle, duration=2) as env:
        env.reset(seed=0)
        state = env.state()
        assert state.shape == (5, 2) and env.state_space.shape == (5, 2)
        image = env.render()
        assert image.shape == (400, 400, 3) and image.dtype == np.uint8
        assert (image == [40, 80, 220]).all(axis=2).any(), "live drones are drawn"
        assert (image == [220, 40, 40]).all(axis=2).any(), "points of interest are drawn"
        space = env.action_space("A")
        space.seed(4)
        first = [space.sample() for _ in range(5)]
        space.seed(4)
        assert [space.sample() for _ in range(5)] == first
        assert all(space.contains(a) for a in first)


def test_step_errors_say_what_is_wrong(circle):
    with maf.ParallelEnv(circle, duration=2) as env:
        with pytest.raises(RuntimeError, match="reset"):
            env.step({})
        env.reset()
        with pytest.raises(KeyError, match="no agent 'Z'"):
            env.step({"Z": 0})
        with pytest.raises(ValueError, match="no action 'UP'"):
            env.step({"A": "UP"})
        with pytest.raises(ValueError, match="an action is 0 to 8"):
            env.step({"A": 9})
        with pytest.raises(ValueError, match="one action per possible agent"):
            env.step(np.zeros(3, dtype=np.int64))
        for wrong in (1.7, True, 1 + 2j, None):
            with pytest.raises(TypeError, match="an action is an integer index or a name"):
                env.step({"A": wrong})
        n = len(env.possible_agents)
        for wrong in (np.full(n, 1.7), np.ones(n, dtype=bool), np.ones(n, dtype=complex), [1.5] * n):
            with pytest.raises(TypeError, match="integer action indices"):
                env.step(wrong)
        env.step(np.ones(n, dtype=np.int32))  # any integer type
        env.step({"A": np.uint8(3)})


def test_config_errors_name_the_json_path(circle):
    circle["agents"][0]["params"]["config"]["delay"] = -5
    with pytest.raises(maf.ConfigError, match=r"agents\[0\]\.params\.config\.delay"):
        maf.ParallelEnv(circle)
    with pytest.raises(maf.ConfigError, match="observation"):
        maf.ParallelEnv(dict(circle, agents=[]), observation="pixels")
    with pytest.raises(maf.ConfigError, match="cannot read"):
        maf.ParallelEnv("/nonexistent/experiment.json")


def test_agents_with_different_delays_are_refused(swarm):
    doc = swarm(4)
    doc["agents"].append(dict(doc["agents"][0], count=1))
    doc["agents"][1]["params"] = {"config": {"agent_id": "slow", "delay": 200},
                                  "controller": {"class_name": "HillClimbingController"}}
    with pytest.raises(maf.ConfigError, match="same delay"):
        maf.ParallelEnv(doc)


def test_episodes_record_when_asked(circle, tmp_path):
    with maf.ParallelEnv(circle, duration=2, out=tmp_path) as env:
        env.reset(seed=0)
        while env.agents:
            env.step({a: "FRONT" for a in env.agents})
        env.reset(seed=1)
    run = maf.load_run(tmp_path / "episode-0")
    assert set(run.positions.agent_id) == {"A", "B", "C", "D", "X"}
    assert (run.positions[run.positions.agent_id == "A"].action.iloc[3:] == "FRONT").all()
    assert (tmp_path / "episode-1" / "positions.csv").exists()
