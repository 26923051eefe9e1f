"""A linear Q-function learns to approach the points of interest, on maf.ParallelEnv with numpy only.

Every drone of the swarm shares one weight matrix: Q(o, a) = W[a] . [o, 1], where o is the drone's pooled
field (9 block means). Epsilon-greedy actions, one TD(0) update per step from all drones at once (the
batched form of step). At the end it compares the greedy policy's return with a random policy's.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/linear_q.py [--episodes 30]
"""

import argparse
import json

import numpy as np

import maf


def swarm(n: int = 40) -> dict:
    """n hill-climber drones and n / 2 points of interest over a square of n / 2 square metres."""
    side = (n / 2) ** 0.5
    area = {"x_min": -side / 2, "x_max": side / 2, "y_min": -side / 2, "y_max": side / 2}
    return {"run": {"name": "linear_q"},
            "environments": [{"class_name": "FieldModulationEnvironment", "params": {"config": {
                "space_limit": area, "modulations": {"uniform": {"count": n // 2, **area}}}}}],
            "agents": [{"class_name": "VirtualDrone2D", "count": n, "params": {
                "config": {"agent_id": "d{i}", "initial_position": {"uniform": area}},
                "controller": {"class_name": "HillClimbingController"}}}]}


def features(o: np.ndarray) -> np.ndarray:
    return np.hstack([o, np.ones((len(o), 1), dtype=o.dtype)])


def episode(env, policy, seed, learn=None):
    """Runs one episode; returns the mean return per drone. `learn(phi, a, r, phi_next, done)` if given."""
    obs, _ = env.reset(seed=seed)
    o = np.stack([obs[a] for a in env.possible_agents])
    total = np.zeros(len(o))
    while env.agents:
        a = policy(o)
        o_next, r, terminated, truncated, _ = env.step(a)
        if learn is not None:
            learn(features(o), a, r, features(o_next), terminated | truncated)
        total += r
        o = o_next
    return total.mean()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    env = maf.ParallelEnv(swarm(), duration=10, seed=args.seed)
    w = np.zeros((9, 10))
    gamma, alpha = 0.9, 0.05

    def learn(phi, a, r, phi_next, done):
        target = r + gamma * (~done) * (phi_next @ w.T).max(axis=1)
        error = target - (phi @ w.T)[np.arange(len(a)), a]
        np.add.at(w, a, alpha * error[:, None] * phi / len(a) * 9)

    def epsilon_greedy(epsilon):
        def policy(o):
            greedy = (features(o) @ w.T).argmax(axis=1)
            explore = rng.random(len(o)) < epsilon
            return np.where(explore, rng.integers(0, 9, len(o)), greedy)
        return policy

    for k in range(args.episodes):
        episode(env, epsilon_greedy(max(0.05, 1 - k / (0.7 * args.episodes))), seed=1000 + k, learn=learn)
    evaluation = range(10, 15)  # starting places the training did not see
    learned = np.mean([episode(env, epsilon_greedy(0.0), seed=s) for s in evaluation])
    random = np.mean([episode(env, lambda o: rng.integers(0, 9, len(o)), seed=s) for s in evaluation])
    climbing = np.mean([episode(env, lambda o: o.argmax(axis=1), seed=s) for s in evaluation])
    env.close()
    print(json.dumps({"episodes": args.episodes, "learned_return": learned, "random_return": random,
                      "hill_climbing_return": climbing,
                      "weights_diagonal": np.diag(w[:, :9]).round(2).tolist()}))


if __name__ == "__main__":
    main()
