"""Reading a run directory back: tables as pandas DataFrames, fields as memory-mapped numpy arrays."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import warnings
from typing import Any, Dict, Optional, Union

import numpy as np


@dataclasses.dataclass
class Run:
    """What a run recorded (README, "Records").

    - `positions`: time_s, agent_id, x, y, z, action, a row per agent per step (PositionLogger)
    - `points_of_interest`: time_s, index, x, y (and z in a 3D world) (PositionLogger), or None
    - `velocities`: time_s, agent_id, vx, vy, vz of the drones that steered (continuous actions) or limited their
      acceleration (max_accel), or None in a run without (PositionLogger)
    - `fields`: per field file, frames x 84 x 84 float32 (frames x 84 x 84 x 84, [z][y][x], for a 3D drone),
      memory-mapped (FieldStateLogger); keyed by the
      file's stem, which is the agent id with characters other than letters, digits, '.', '-', '_' as '_'
    - `field_index`: per field file, its frame, time_s, action table
    - `config`: the resolved experiment; `summary`: why the run stopped and per-component counts
    """

    path: pathlib.Path
    config: Dict[str, Any]
    summary: Optional[Dict[str, Any]]
    positions: Any
    points_of_interest: Any
    fields: Dict[str, np.ndarray]
    field_index: Dict[str, Any]
    velocities: Any = None


def _read_json(file: pathlib.Path) -> Optional[Dict[str, Any]]:
    if not file.exists():
        return None
    try:
        return json.loads(file.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{file} is not valid JSON (line {e.lineno}): the run may have been cut short") from None


def load_run(directory: Union[str, os.PathLike]) -> Run:
    """Reads the run in `directory` (what maf.run returns, or runs/NAME/TIMESTAMP)."""
    import pandas as pd

    path = pathlib.Path(directory)
    if not (path / "config.json").exists():
        raise FileNotFoundError(f"{path} is not a maf run directory (it has no config.json)")
    tables = {}
    for name in ("positions", "points_of_interest", "velocities"):
        file = path / f"{name}.csv"
        tables[name] = pd.read_csv(file, dtype={"agent_id": str}) if file.exists() else None
    fields: Dict[str, np.ndarray] = {}
    index: Dict[str, Any] = {}
    for file in sorted((path / "fields").glob("*.npy")):
        try:
            fields[file.stem] = np.load(file, mmap_mode="r", allow_pickle=False)
        except (ValueError, OSError, EOFError) as e:  # one corrupt record costs its own fields, as in maf plot
            warnings.warn(f"{file} is skipped: it is not a readable .npy ({e})", RuntimeWarning, stacklevel=2)
            continue
        csv = file.with_suffix(".csv")
        if csv.exists():
            index[file.stem] = pd.read_csv(csv)
    return Run(path=path, config=_read_json(path / "config.json") or {}, summary=_read_json(path / "summary.json"),
               positions=tables["positions"], points_of_interest=tables["points_of_interest"], fields=fields,
               field_index=index, velocities=tables["velocities"])
