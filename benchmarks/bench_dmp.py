"""Time DMP rollouts: three 3-D DMPs over 5,000 control ticks of 1 ms.

``python benchmarks/bench_dmp.py [--repeats N] [--seed S]``. The DMPs are
fitted to minimum-jerk reaches (as the scenarios do) and then perturbed with seeded Gaussian noise
of the size of their parameters, so that the timing is not that of one lucky parameter vector.
Prints the median wall time of rolling out all three (positions, velocities, accelerations), the
time per DMP and the ticks integrated per second.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from mtof_gym.tasks.dmp import DMP
from mtof_gym.tasks.minimum_jerk import minimum_jerk

N_TICKS = 5000
DT = 1e-3  # [s]
REACHES = (  # (start, goal, duration [s]) of each task, metres in the world frame
    ((0.22, 0.16, 0.65), (0.45, 0.00, 0.81), 4.0),
    ((0.22, -0.16, 0.65), (-0.17, -0.18, 0.80), 4.0),
    ((0.22, 0.16, 0.65), (0.06, 0.45, 0.65), 3.0),
)


def make_dmps(rng: np.random.Generator) -> list[DMP]:
    """One DMP per reach of ``REACHES``, fitted, then with seeded noise on its parameters."""
    dmps = []
    for y0, goal, duration in REACHES:
        ts = np.arange(round(duration / DT) + 1) * DT
        pos, vel, acc = minimum_jerk(y0, goal, duration, ts)
        dmp = DMP.fit(ts, pos, yds=vel, ydds=acc)
        theta = dmp.params
        theta = theta + rng.normal(size=theta.size) * np.abs(theta)
        widths = dmp.param_group_labels() == "sigma2"
        theta[widths] = np.maximum(np.abs(theta[widths]), 1e-4)
        dmps.append(dmp.with_params(theta))
    return dmps


def main(argv: list[str] | None = None) -> None:
    """Time the rollouts and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50, help="timed repetitions")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameter noise")
    args = parser.parse_args(argv)

    dmps = make_dmps(np.random.default_rng(args.seed))
    ts = np.arange(N_TICKS) * DT
    for dmp in dmps:  # warm-up
        dmp.rollout(ts)
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        for dmp in dmps:
            dmp.rollout(ts)
        times.append(time.perf_counter() - start)
    median = statistics.median(times)
    print(
        f"rollout of {len(dmps)} 3-D DMPs x {N_TICKS} ticks ({DT * 1e3:g} ms): "
        f"median {median * 1e3:.2f} ms over {args.repeats} repeats "
        f"(min {min(times) * 1e3:.2f} ms, max {max(times) * 1e3:.2f} ms)"
    )
    print(
        f"per DMP {median / len(dmps) * 1e3:.2f} ms; "
        f"{N_TICKS / median:,.0f} ticks/s for all three, "
        f"{len(dmps) * N_TICKS / median:,.0f} DMP-ticks/s"
    )


if __name__ == "__main__":
    main()
