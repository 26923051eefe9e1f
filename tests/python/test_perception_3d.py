"""The 3D field of docs/perception-3d.md written again in numpy, from the spec alone, against `maf field`.

Nothing here shares code with the C++: the steps are numpy's (a dense grid of gaussians, the walls written
over, the centre clipped, a linear resize along each axis in turn), so a misreading of the spec in either one
shows as a difference.
"""

import json
import os
import subprocess

import numpy as np
import pytest

MAF = os.environ.get("MAF_EXECUTABLE", "maf")


def action_names():
    """k = 9 l + 3 i + j; z first, then x, then y; the centre is STOP."""
    zs, ys, xs = ["DOWN", "", "UP"], ["RIGHT", "", "LEFT"], ["BACK", "", "FRONT"]
    names = []
    for l in range(3):
        for i in range(3):
            for j in range(3):
                parts = [p for p in (zs[l], xs[j], ys[i]) if p]
                names.append("_".join(parts) or "STOP")
    return names


def field_3d(case):
    n = case.get("field_size", 84)
    sigma = case.get("sigma", 10.0)
    centre = np.array(case["center"], dtype=float)
    v = case.get("vicinity_limit", {})
    vicinity = np.array([v.get("x", 0.5), v.get("y", 0.5), v.get("z", 0.5)])
    low, high, span = centre - vicinity, centre + vicinity, 2 * vicinity

    def cell(value, axis):
        return int(np.clip(np.rint((value - low[axis]) / span[axis] * (n - 1)), 0, n - 1))  # rint: half to even

    s, r, q = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    f = np.zeros((n, n, n))
    for key, amplitude in (("neighbours", -1.5), ("points_of_interest", 1.0)):
        for p in case.get(key, []):
            p = np.array(p, dtype=float)
            if np.all(low <= p) and np.all(p <= high):
                qn, rn, sn = cell(p[0], 0), cell(p[1], 1), cell(p[2], 2)
                f += amplitude * np.exp(-((q - qn) ** 2 + (r - rn) ** 2 + (s - sn) ** 2) / (2 * sigma**2))
    b = case["space_limit"]
    outside = ((q < cell(b["x_min"], 0)) | (q > cell(b["x_max"], 0)) | (r < cell(b["y_min"], 1)) |
               (r > cell(b["y_max"], 1)) | (s < cell(b["z_min"], 2)) | (s > cell(b["z_max"], 2)))
    f[outside] = -1.0
    c = max(2, n // 2)
    start = n // 2 - c // 2
    f = f[start:start + c, start:start + c, start:start + c]
    position = np.arange(n) * (c - 1) / (n - 1)
    lower = np.minimum(np.floor(position).astype(int), c - 1)
    weight = np.where(lower >= c - 1, 0.0, position - lower)
    upper = np.minimum(lower + 1, c - 1)
    for axis in range(3):
        shape = [1, 1, 1]
        shape[axis] = n
        w = weight.reshape(shape)
        f = np.take(f, lower, axis=axis) * (1 - w) + np.take(f, upper, axis=axis) * w
    block = n // 3
    pooled = f[:3 * block, :3 * block, :3 * block].reshape(3, block, 3, block, 3, block).sum(axis=(1, 3, 5))
    g = pooled.reshape(27)
    if np.all(np.abs(g - g[0]) <= 1e-3 + 1e-5 * abs(g[0])):
        action = 13
    else:
        best = g.max()
        action = int(np.argmax(g >= best - 1e-6 * max(1.0, abs(best))))
    return f, pooled, action_names()[action]


def scenes():
    rng = np.random.default_rng(7)
    arena = {"x_min": -2.5, "x_max": 1.5, "y_min": -1.0, "y_max": 2.0, "z_min": 0.0, "z_max": 2.0}
    cases = []
    for k, size in enumerate([84, 84, 21, 27, 33, 42]):
        centre = [rng.uniform(-2.7, 1.7), rng.uniform(-1.2, 2.2), rng.uniform(-0.2, 0.8 if k == 1 else 2.2)]
        def around(count):
            return [[c + rng.uniform(-0.7, 0.7) for c in centre] for _ in range(count)]
        case = {"center": centre, "neighbours": around(rng.integers(0, 6)), "points_of_interest": around(rng.integers(1, 7)),
                "space_limit": arena, "field_size": size}
        if k % 2:
            case["vicinity_limit"] = {"x": rng.uniform(0.3, 1.2), "y": rng.uniform(0.3, 1.2), "z": rng.uniform(0.3, 1.2)}
        cases.append(case)
    # The drone on the floor's edge, a point of interest straight above it: the floor's wall and UP.
    cases.append({"center": [0.0, 0.0, 0.1], "points_of_interest": [[0.0, 0.0, 0.3]], "space_limit": arena, "field_size": 42})
    return cases


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    cases = scenes()
    path = tmp_path_factory.mktemp("scenes") / "cases.json"
    path.write_text(json.dumps({"cases": cases}))
    out = {}
    for mode, flags in (("reference", ["--reference"]), ("fast", [])):
        run = subprocess.run([MAF, "field", str(path), *flags], capture_output=True, text=True, check=True)
        out[mode] = json.loads(run.stdout)["results"]
    return cases, out


@pytest.mark.parametrize("mode", ["reference", "fast"])
def test_maf_field_in_3d_matches_numpy_on_every_scene(results, mode):
    cases, out = results
    actions = []
    for case, got in zip(cases, out[mode]):
        field, pooled, action = field_3d(case)
        mine = np.array(got["field"], dtype=float)
        assert mine.shape == field.shape
        assert np.max(np.abs(mine - field)) <= 1e-5, f"{mode}: field differs at {case['center']}"
        assert np.allclose(np.array(got["pooled_sum"]), pooled, rtol=1e-5, atol=1e-4 * block_cells(case))
        assert got["action"] == action
        actions.append(action)
    assert actions[-1] == "UP", "the point above, the floor below"
    assert len(set(actions)) >= 3, f"the scenes should lead to varied actions, not {actions}"


def block_cells(case):
    return (case.get("field_size", 84) // 3) ** 3 * 1e-3


def test_a_2d_scenario_still_answers_in_2d(tmp_path):
    path = tmp_path / "flat.json"
    path.write_text(json.dumps({"center": [0, 0], "points_of_interest": [[0.1, 0]]}))
    got = json.loads(subprocess.run([MAF, "field", str(path)], capture_output=True, text=True, check=True).stdout)
    assert np.array(got["field"]).shape == (84, 84) and got["action"] == "FRONT"
