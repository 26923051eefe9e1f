"""Agent-steps per second of maf.ParallelEnv's batched form (decision-only, pooled observations), and of
its dict form, at a few swarm sizes; the median of repeated episodes. Prints JSON.

    PYTHONPATH=build/release/python /usr/bin/python3 bench/python_env.py [--agents 10000] [--steps 100]
"""

import argparse
import json
import statistics
import time

import numpy as np

import maf


def swarm(n: int) -> dict:
    """swarm_10k's layout scaled: 2 drones and 1 point of interest per square metre."""
    side = (n / 2) ** 0.5
    area = {"x_min": -side / 2, "x_max": side / 2, "y_min": -side / 2, "y_max": side / 2}
    return {"run": {"name": f"bench_{n}"},
            "environments": [{"class_name": "FieldModulationEnvironment", "params": {"config": {
                "space_limit": area, "modulations": {"uniform": {"count": n // 2, **area}}}}}],
            "agents": [{"class_name": "VirtualDrone2D", "count": n, "params": {
                "config": {"agent_id": "d{i}", "initial_position": {"uniform": area}},
                "controller": {"class_name": "HillClimbingController"}}}]}


def measure(n: int, steps: int, repetitions: int, batched: bool) -> dict:
    env = maf.ParallelEnv(swarm(n), duration=(steps + 3) * 0.1)
    rates = []
    for r in range(repetitions):
        obs, _ = env.reset(seed=r)
        o = np.stack([obs[a] for a in env.possible_agents])
        start = time.perf_counter()
        for _ in range(steps):
            actions = np.argmax(o, axis=1)  # a greedy policy in numpy
            if batched:
                o, rewards, terminations, truncations, _ = env.step(actions)
            else:
                d, *_ = env.step(dict(zip(env.possible_agents, actions.tolist())))
                o = np.stack([d.get(a, np.zeros(9, np.float32)) for a in env.possible_agents])
        rates.append(n * steps / (time.perf_counter() - start))
    env.close()
    return {"agents": n, "form": "batched" if batched else "dict", "steps": steps,
            "agent_steps_per_s": statistics.median(rates), "runs": len(rates)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="*", default=[100, 1000, 10000])
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--repetitions", type=int, default=5)
    args = parser.parse_args()
    results = [measure(n, args.steps, args.repetitions, batched) for n in args.agents for batched in (True, False)]
    print(json.dumps({"maf": maf.__version__, "results": results}, indent=2))


if __name__ == "__main__":
    main()
