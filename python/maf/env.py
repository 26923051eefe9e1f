"""maf.ParallelEnv: an experiment as a multi-agent environment with the semantics of PettingZoo's Parallel
API, stepped in lock step under the virtual clock (or paced in real time for real drones)."""

from __future__ import annotations

import functools
import json
import os
import threading
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _maf, spaces

STOP = 4  # the action of 2D agents that are given none (see maf.ACTIONS); 3D agents' is 13 (maf.ACTIONS_3D)


def _one_at_a_time(method):
    """Calls of the method from several threads run one after the other: the episode is one object, and the
    runtime underneath is stepped by one caller at a time."""

    @functools.wraps(method)
    def serialised(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return serialised


class ParallelEnv:
    """The drones of an experiment, every one with a controller, take their actions from `step`.

    - `observation`: "pooled" (each drone's field as 3x3 block means, 9 float32 in action order, what the
      hill climber decides on; the drones then skip building fields) or "field" (the 84x84 field). For 3D drones
      (VirtualDrone3D, CFDrone3D) the pooled values are the 27 3x3x3 block means and the field is 84x84x84
      ([z][y][x]); the actions are then Discrete(27), in the order of maf.ACTIONS_3D. The drones of one
      environment all move in 2D or all in 3D.
    - `duration`: an episode's simulated seconds; every agent is truncated at the end.
    - `seed`: the first episode's seed; `reset()` without a seed takes the next one.
    - `realtime`: each step waits for the drones' period on the wall clock (CFDrone2D over real or virtual
      Crazyflies); `close()` lands them.
    - `out`: keep the experiment's log handlers; episode k records in `out/episode-k`.
    - `reward`: weights of the reward terms (docs/learning.md, "Reward"); `jitter`: metres by which each
      episode moves the drones' starting points (seeded).

    - `actions`: "discrete" (an index into maf.ACTIONS or ACTIONS_3D, Discrete(9) or Discrete(27)), or continuous
      (docs/continuous-actions.md): "velocity", a Box of d = 2 or 3 components (vx, vy[, vz]) in m/s, each in
      [-max_vel, max_vel] of the agent's drone; "polar", a Box (speed, heading[, elevation]) with speed in
      [0, max_vel], heading in [-pi, pi] (radians counter-clockwise from +x) and elevation in [-pi/2, pi/2]. A
      continuous action outside its Box is clipped into it (a heading beyond pi is the same direction as its
      angle less 2 pi, and is taken as it is), the drone then clamps the
      speed to max_vel and its max_accel limits the change; NaN or infinite values, or another shape, raise
      ValueError.

    An agent that leaves the arena is terminated: it leaves `agents` and hovers where it is. `step` also takes
    an array of one action per possible agent and then returns arrays (the batched form, for large swarms): an
    (agents,) integer array, or for continuous actions an (agents, d) float array.
    """

    metadata = {"name": "maf_parallel_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, config: Any, observation: str = "pooled", duration: float = 30.0, seed: int = 0,
                 threads: int = 0, realtime: bool = False, out: Union[str, os.PathLike, None] = None,
                 reward: Optional[Mapping[str, float]] = None, jitter: float = 0.0,
                 render_mode: Optional[str] = "rgb_array", actions: str = "discrete"):
        from . import _check_seed, _document, _registry

        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: \"rgb_array\" or None, not {render_mode!r}")
        if actions not in ("discrete", "velocity", "polar"):
            raise ValueError(f"actions: \"discrete\", \"velocity\" or \"polar\", not {actions!r}")
        self.action_kind = actions
        text, source = _document(config)
        self.render_mode = render_mode
        self._lock = threading.RLock()
        self._core = _maf.Env(_registry(), text, source, observation, float(duration), _check_seed(seed), int(threads),
                              bool(realtime), None if out is None else os.fspath(out), json.dumps(dict(reward or {})),
                              float(jitter))
        self.possible_agents = list(self._core.agents)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list = []
        self._done = np.zeros(len(self.possible_agents), dtype=bool)
        self._observations: Optional[np.ndarray] = None
        self.dimensions: int = self._core.dimensions
        self.actions: tuple = tuple(self._core.action_names)
        self._stop = self._core.stop
        shape = (len(self.actions),) if observation == "pooled" else (84,) * self.dimensions
        self._observation_space = functools.lru_cache(maxsize=None)(
            lambda agent: spaces.box(-np.inf, np.inf, shape, np.float32))
        self._max_speeds = np.asarray(self._core.max_speeds, dtype=np.float64)
        if actions != "discrete" and np.any(self._max_speeds <= 0):
            slow = [a for a, v in zip(self.possible_agents, self._max_speeds) if v <= 0]
            raise ValueError(f"actions={actions!r}: the drones {slow[:5]} have no max_vel; continuous actions need "
                             "drones that steer (VirtualDrone2D/3D, CFDrone2D/3D)")
        self._action_space = functools.lru_cache(maxsize=None)(self._make_action_space)
        self.state_space = spaces.box(-np.inf, np.inf, (len(self.possible_agents), self.dimensions), np.float64)

    # The Parallel API -----------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> Any:
        """The same object on every call for an agent."""
        self._check_agent(agent)
        return self._observation_space(agent)

    def action_space(self, agent: str) -> Any:
        """Discrete(9), an action's index in maf.ACTIONS (3D drones: Discrete(27), maf.ACTIONS_3D), or the Box of
        a continuous `actions` (see the class). The same object on every call for an agent."""
        self._check_agent(agent)
        return self._action_space(agent)

    @property
    def num_agents(self) -> int:
        return len(self.agents)

    @property
    def max_num_agents(self) -> int:
        return len(self.possible_agents)

    @_one_at_a_time
    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None) -> Tuple[dict, dict]:
        """Starts an episode (the last one is shut down). Returns observations and infos for every agent."""
        from . import _check_seed

        self._observations = self._core.reset(_check_seed(seed))
        self._done[:] = False
        self.agents = list(self.possible_agents)
        observations = {a: self._observations[i] for i, a in enumerate(self.possible_agents)}
        return observations, {a: {} for a in self.possible_agents}

    @_one_at_a_time
    def step(self, actions: Union[Mapping[str, Any], Sequence[int], np.ndarray]) -> tuple:
        """One step of every drone. With a dict of actions (agents without one hold: STOP): dicts of the agents
        that were live, and finished agents leave `agents`. With an array of one action per possible agent:
        arrays over all possible agents (observations, rewards, terminations, truncations) and an empty
        infos dict; the actions of finished agents are ignored."""
        if self._observations is None:
            raise RuntimeError("step() before reset(): call reset() to start an episode")
        if not self.agents:
            raise RuntimeError("the episode is over (no live agents): call reset()")
        batched = not isinstance(actions, Mapping)
        live = ~self._done
        if self.action_kind == "discrete":
            chosen = self._batched_actions(actions) if batched else self._dict_actions(actions)
            chosen[self._done] = self._stop
            observations, rewards, outside, truncated = self._core.step(chosen)
        else:
            continuous = self._continuous(actions, batched)
            continuous[self._done] = 0.0  # no velocity, or no speed
            observations, rewards, outside, truncated = self._core.step_continuous(continuous,
                                                                                   self.action_kind == "polar")
        self._observations = observations
        rewards[~live] = 0.0
        self._done |= outside
        terminations = self._done.copy()
        truncations = np.full(len(self.possible_agents), bool(truncated))
        if batched:
            self.agents = [] if truncated else [a for a, d in zip(self.possible_agents, self._done) if not d]
            return observations, rewards, terminations, truncations, {}
        were_live = [a for a, l in zip(self.possible_agents, live) if l]
        result = ({a: observations[self._index[a]] for a in were_live},
                  {a: float(rewards[self._index[a]]) for a in were_live},
                  {a: bool(terminations[self._index[a]]) for a in were_live},
                  {a: bool(truncated) for a in were_live},
                  {a: {} for a in were_live})
        self.agents = [] if truncated else [a for a in were_live if not self._done[self._index[a]]]
        return result

    @_one_at_a_time
    def state(self) -> np.ndarray:
        """Every possible agent's position (x, y) in metres, shape (agents, 2); in 3D (x, y, z), (agents, 3)."""
        return self._core.positions()

    @_one_at_a_time
    def render(self, size: int = 400) -> Optional[np.ndarray]:
        """The arena as an RGB array (size x size x 3, uint8): walls grey, points of interest red, live drones
        blue, finished ones grey; a 3D arena seen from above. None when render_mode is None."""
        if self.render_mode is None:
            return None
        image = np.full((size, size, 3), 255, dtype=np.uint8)
        x_min, x_max, y_min, y_max = self._core.arena[:4]
        positions = self._core.positions()[:, :2]
        points = self._core.points()[:, :2]
        if not np.all(np.isfinite([x_min, x_max, y_min, y_max])):  # no environment: frame the drones
            everything = np.vstack([positions, points]) if len(points) else positions
            x_min, y_min = everything.min(axis=0) - 0.5
            x_max, y_max = everything.max(axis=0) + 0.5
        span = max(x_max - x_min, y_max - y_min) * 1.1
        cx, cy = (x_min + x_max) / 2, (y_min + y_max) / 2

        def pixels(xy: np.ndarray) -> np.ndarray:
            column = (xy[:, 0] - cx) / span * size + size / 2
            row = size / 2 - (xy[:, 1] - cy) / span * size  # +y up
            return np.stack([row, column], axis=1).round().astype(int)

        corners = pixels(np.array([[x_min, y_max], [x_max, y_min]]))
        (r0, c0), (r1, c1) = np.clip(corners, 0, size - 1)
        image[r0, c0:c1 + 1] = image[r1, c0:c1 + 1] = 128
        image[r0:r1 + 1, c0] = image[r0:r1 + 1, c1] = 128
        radius = max(1, size // 200)

        def dots(xy: np.ndarray, colour: Sequence[int]) -> None:
            for r, c in pixels(xy) if len(xy) else []:
                image[max(r - radius, 0):r + radius + 1, max(c - radius, 0):c + radius + 1] = colour

        dots(points, (220, 40, 40))
        dots(positions[~self._done], (40, 80, 220))
        dots(positions[self._done], (150, 150, 150))
        return image

    @_one_at_a_time
    def close(self) -> None:
        """Ends the episode: records flushed, real drones landed."""
        self._core.close()
        self.agents = []

    def __enter__(self) -> "ParallelEnv":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def unwrapped(self) -> "ParallelEnv":
        return self

    # More than the Parallel API ------------------------------------------------------------------------

    @property
    def period(self) -> float:
        """Seconds of simulated (or real) time per step."""
        return self._core.period_s

    @property
    def time(self) -> float:
        """The episode's time at the last step, in seconds."""
        return self._core.now_s

    @property
    def late_steps(self) -> int:
        """Real-time episodes: steps that began after their time (the caller or the drones were slow)."""
        return self._core.late_ticks

    @property
    def points_of_interest(self) -> np.ndarray:
        return self._core.points()

    # Helpers ---------------------------------------------------------------------------------------------

    def _check_agent(self, agent: str) -> None:
        if agent not in self._index:
            raise KeyError(f"no agent {agent!r}: the agents are {self.possible_agents[:5]}"
                           + (" ..." if len(self.possible_agents) > 5 else ""))

    def _make_action_space(self, agent: str) -> Any:
        if self.action_kind == "discrete":
            return spaces.discrete(len(self.actions))
        v = self._max_speeds[self._index[agent]]
        d = self.dimensions
        if self.action_kind == "velocity":
            return spaces.box(np.full(d, -v), np.full(d, v), (d,), np.float32)
        low = [0.0, -np.pi, -np.pi / 2][:d]
        high = [v, np.pi, np.pi / 2][:d]
        return spaces.box(np.array(low), np.array(high), (d,), np.float32)

    def _continuous(self, actions: Any, batched: bool) -> np.ndarray:
        """Continuous actions as (agents, 3) rows clipped into their Boxes, for the core: velocities (vx, vy, vz), or
        (speed, heading, elevation); agents without an action in a dict hold (zero velocity, or speed)."""
        d = self.dimensions
        given = np.zeros((len(self.possible_agents), d))
        if batched:
            a = np.asarray(actions)
            if a.dtype.kind not in "fiu":
                raise TypeError(f"step() takes an (agents, {d}) float array of continuous actions, found {a.dtype}")
            if a.shape != (len(self.possible_agents), d):
                raise ValueError(f"step() takes one {d}-component action per possible agent: an array of shape "
                                 f"({len(self.possible_agents)}, {d}), found {a.shape}")
            given[:] = a
        else:
            for agent, action in actions.items():
                self._check_agent(agent)
                a = np.asarray(action)
                if a.dtype.kind not in "fiu" or a.shape != (d,):
                    raise ValueError(f"{agent}: a {self.action_kind} action is {d} numbers, found {action!r}")
                given[self._index[agent]] = a
        if not np.all(np.isfinite(given)):
            bad = [a for a, row in zip(self.possible_agents, given) if not np.all(np.isfinite(row))]
            raise ValueError(f"continuous actions must be finite: {bad[:5]} are not")
        v = self._max_speeds[:, None]
        out = np.zeros((len(self.possible_agents), 3))
        if self.action_kind == "velocity":
            out[:, :d] = np.clip(given, -v, v)
            return out
        out[:, 0] = np.clip(given[:, 0], 0.0, self._max_speeds)
        out[:, 1] = given[:, 1]  # any heading is a direction: nothing to clip
        if d == 3:
            out[:, 2] = np.clip(given[:, 2], -np.pi / 2, np.pi / 2)
        return out

    def _batched_actions(self, actions: Union[Sequence[int], np.ndarray]) -> np.ndarray:
        given = np.asarray(actions)
        if given.size and given.dtype.kind not in "iu":  # floats, booleans, complex and objects would be truncated or cast
            raise TypeError(f"step() takes integer action indices, found an array of {given.dtype}")
        chosen = given.astype(np.int64).reshape(-1)
        if chosen.shape[0] != len(self.possible_agents):
            raise ValueError(f"step() takes one action per possible agent: {len(self.possible_agents)} agents, "
                             f"{chosen.shape[0]} actions")
        return chosen

    def _dict_actions(self, actions: Mapping[str, Any]) -> np.ndarray:
        chosen = np.full(len(self.possible_agents), self._stop, dtype=np.int64)
        for agent, action in actions.items():
            self._check_agent(agent)
            chosen[self._index[agent]] = self._action_index(action)
        return chosen

    def _action_index(self, action: Any) -> int:
        """An action by index (int or numpy integer) or by name ("FRONT"; in 3D "UP_FRONT")."""
        if isinstance(action, str):
            try:
                return self.actions.index(action)
            except ValueError:
                raise ValueError(f"no action {action!r}: the actions are {', '.join(self.actions)}") from None
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
            raise TypeError(f"an action is an integer index or a name, not {action!r} ({type(action).__name__})")
        return int(action)
