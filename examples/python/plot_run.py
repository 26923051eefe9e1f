"""Runs circle_around_center for 30 simulated seconds, reads the run with pandas and plots each drone's
path and its distance to the nearest point of interest with matplotlib.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/plot_run.py [--out paths.png]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")  # files, no window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import maf  # noqa: E402

EXPERIMENT = pathlib.Path(__file__).resolve().parents[2] / "experiments" / "circle_around_center.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="paths.png")
    parser.add_argument("--duration", type=float, default=30)
    args = parser.parse_args()
    run = maf.load_run(maf.run(EXPERIMENT, clock="virtual", duration=args.duration, seed=1))
    positions, points = run.positions, run.points_of_interest

    figure, (paths, distances) = plt.subplots(1, 2, figsize=(11, 4.5))
    for agent, track in positions.groupby("agent_id"):
        paths.plot(track.x, track.y, label=agent, linewidth=1)
        # distance to the nearest point of interest at each sample time
        at = points.set_index("time_s")
        nearest = [np.hypot(p.x - at.loc[[t]].x.to_numpy(), p.y - at.loc[[t]].y.to_numpy()).min()
                   if t in at.index else np.nan for t, p in zip(track.time_s, track.itertuples())]
        distances.plot(track.time_s, nearest, label=agent, linewidth=1)
    last = points[points.time_s == points.time_s.max()]
    paths.scatter(last.x, last.y, marker="x", color="black", label="points of interest")
    paths.set(xlabel="x (m)", ylabel="y (m)", title="paths", aspect="equal")
    distances.set(xlabel="time (s)", ylabel="m", title="distance to the nearest point of interest")
    paths.legend(fontsize="small")
    figure.tight_layout()
    figure.savefig(args.out, dpi=100)
    print(f"{args.out}: {positions.agent_id.nunique()} drones, {len(positions)} rows from {run.path}")


if __name__ == "__main__":
    main()
