"""maf from Python: run experiments, step them as a PettingZoo-style parallel environment, read runs back.

    import maf
    run_dir = maf.run("experiments/circle_around_center.json", clock="virtual", duration=20)
    run = maf.load_run(run_dir)          # positions and points of interest as pandas DataFrames
    env = maf.ParallelEnv("experiments/circle_around_center.json")
    observations, infos = env.reset(seed=0)

See docs/python.md.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import pathlib
from typing import Any, Mapping, Optional, Union

from . import _maf
from ._maf import ConfigError

__version__: str = _maf.version

#: The nine actions, in action order: an action's index is its position here.
ACTIONS: tuple = tuple(_maf.action_names)
ACTIONS_3D: tuple = tuple(_maf.action_names_3d)  # the 27 actions of 3D drones, STOP (index 13) in the middle

Config = Union[str, os.PathLike, Mapping[str, Any]]


class RunError(RuntimeError):
    """A run that started and failed: a component raised, a child process died, a server was lost."""


_shared_registry: Optional[_maf.Registry] = None


def _registry() -> _maf.Registry:
    """maf's classes, made once per interpreter (plugins an experiment loads stay loaded)."""
    global _shared_registry
    if _shared_registry is None:
        _shared_registry = _maf.Registry()
    return _shared_registry


_MAX_NESTING = 64  # as for experiment files: deeper, the C++ parser would overflow its stack


def _check_mapping(config: Mapping) -> None:
    """Refuses what a JSON experiment file could not hold, naming where: nesting deeper than 64 levels (json.dumps
    would raise RecursionError), NaN and infinities (JSON has no such numbers) and keys that are not strings."""
    stack = [(config, "", 1)]
    while stack:
        value, path, depth = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{path or 'the config'}: {value} is not a JSON number; give a finite number")
        if isinstance(value, (Mapping, list, tuple)):
            if depth > _MAX_NESTING:
                raise ConfigError(f"{path}: dicts and lists nested deeper than {_MAX_NESTING} levels")
            if isinstance(value, Mapping):
                for key, item in value.items():
                    if not isinstance(key, str):
                        raise ConfigError(f"{path or 'the config'}: the key {key!r} is not a string")
                    stack.append((item, f"{path}.{key}" if path else key, depth + 1))
            else:
                stack.extend((item, f"{path}[{i}]", depth + 1) for i, item in enumerate(value))


def _document(config: Config) -> tuple:
    """The JSON text of a config given as a file or a dict, and the file it counts as coming from (whose
    folder is where the config's files and Python modules are found; for a dict, the working directory)."""
    if isinstance(config, (str, os.PathLike)):
        path = pathlib.Path(config)
        return _maf.read_json_file(os.fspath(path)), str(path.resolve())  # at most 64 MiB: not /dev/zero
    if isinstance(config, Mapping):
        _check_mapping(config)
        name = config.get("run", {}).get("name", "experiment") if isinstance(config.get("run"), Mapping) else "experiment"
        return json.dumps(config), str(pathlib.Path.cwd() / f"{name}.json")
    raise TypeError(f"config: a path to an experiment file or a dict, not {type(config).__name__}")


def _check_seed(seed: Any, name: str = "seed") -> Optional[int]:
    """A seed is None or an integer from 0 to 2**64 - 1 (not a bool or a float)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ConfigError(f"{name}: an integer from 0 to 2**64 - 1, not {type(seed).__name__} {seed!r}")
    if not 0 <= int(seed) < 2**64:
        raise ConfigError(f"{name}: an integer from 0 to 2**64 - 1, found {int(seed)}")
    return int(seed)


def validate(config: Config) -> None:
    """Checks an experiment as `maf validate` does; raises ConfigError naming the JSON path of a mistake."""
    text, source = _document(config)
    _maf.validate(_registry(), text, source)


def run(config: Config, clock: Optional[str] = None, duration: Optional[float] = None, seed: Optional[int] = None,
        out: Union[str, os.PathLike, None] = None, threads: Optional[int] = None,
        log_level: str = "warn") -> pathlib.Path:
    """Runs an experiment as `maf run` does and returns its run directory.

    `clock` ("realtime" or "virtual"), `duration` (seconds), `seed`, `out` (the exact run directory) and
    `threads` override the config's `run` section. Raises ConfigError before anything starts, RunError if
    the run failed, and KeyboardInterrupt after a Ctrl-C has stopped the run (its records are complete)."""
    text, source = _document(config)
    seed = _check_seed(seed)
    try:
        directory, interrupted = _maf.run(_registry(), text, source, clock, duration, seed,
                                          None if out is None else os.fspath(out), threads, log_level)
    except ConfigError:
        raise
    except RuntimeError as e:
        raise RunError(str(e)) from None
    if interrupted:
        raise KeyboardInterrupt(f"the run was stopped; its records are in {directory}")
    return pathlib.Path(directory).resolve()


from . import spaces  # noqa: E402
from .env import ParallelEnv  # noqa: E402
from .records import Run, load_run  # noqa: E402

__all__ = ["ACTIONS", "ACTIONS_3D", "ConfigError", "ParallelEnv", "Run", "RunError", "__version__", "load_run", "run", "spaces",
           "validate"]
