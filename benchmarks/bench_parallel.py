"""Speed-up of the process backend over serial evaluation, for one population.

Evaluates the same seeded population of 8 actions (PI^BB's first population with the default
sigma) of ``MTOF-Configuration-v1`` with the serial backend and with the process backend (2
workers), checks that both give the same costs, and prints the wall times and their ratio. Pool
start-up (spawning the workers and building one env each) is timed separately: it is paid once
per run, not per update. Target: speed-up >= 1.7 on 2 free cores. As a control it also times a
pure-Python loop on the same number of processes: on shared machines that figure, not the
evaluator, bounds the speed-up.

    python benchmarks/bench_parallel.py [--env-id ID] [--popsize 8] [--workers 2] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import optimizers
from mtof_gym.run.optimize import EnvSpec, ProcessEvaluator, SerialEvaluator, sigma_vector


def _burn(n: int = 5_000_000) -> float:
    """Seconds a pure-Python loop of ``n`` iterations takes."""
    start = time.perf_counter()
    total = 0
    for i in range(n):
        total += i * i
    return time.perf_counter() - start


def free_cores(workers: int) -> float:
    """Control: the speed-up a pure-Python loop gets from ``workers`` processes right now.

    About ``workers`` on idle cores; lower when other jobs share them (then the env's speed-up is
    bounded by this figure, not by the evaluator).
    """
    from concurrent.futures import ProcessPoolExecutor

    single = _burn()
    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(_burn, [1000] * workers))  # start the workers first
        start = time.perf_counter()
        list(pool.map(_burn, [5_000_000] * workers))
        parallel = time.perf_counter() - start
    return workers * single / parallel


def main() -> None:
    """Time both backends and the control; print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env-id", default="MTOF-Configuration-v1")
    parser.add_argument("--popsize", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    spec = EnvSpec(args.env_id)
    start = time.perf_counter()
    env = spec.make()  # built outside the timed batch
    serial = SerialEvaluator(spec, env=env)
    build = time.perf_counter() - start
    labels = env.unwrapped.parameters.labels
    opt = optimizers.make(
        "pibb",
        mean=np.zeros(labels.size),
        sigma=sigma_vector(labels),
        popsize=args.popsize,
        seed=args.seed,
        bounds=(-1.0, 1.0),
    )
    population = opt.ask()

    start = time.perf_counter()
    expected = serial.map(population)
    t_serial = time.perf_counter() - start
    serial.close()

    start = time.perf_counter()
    pool = ProcessEvaluator(spec, args.workers)
    startup = time.perf_counter() - start
    start = time.perf_counter()
    got = pool.map(population)
    t_process = time.perf_counter() - start
    pool.close()

    load = os.getloadavg()[0]
    control = free_cores(args.workers)
    same = all(e["cost"] == g["cost"] for e, g in zip(expected, got, strict=True))
    episode = np.mean([r["wall_time"] for r in expected])
    print(f"{args.env_id}: population of {args.popsize}, episode {episode:.2f} s (serial mean)")
    print(f"serial:            {t_serial:6.2f} s  (env build {build:.2f} s, not included)")
    print(
        f"process x{args.workers}:        {t_process:6.2f} s  (pool start-up {startup:.2f} s, "
        "not included)"
    )
    print(f"speed-up:          {t_serial / t_process:6.2f}x  (target >= 1.7x on 2 free cores)")
    print(f"same costs:        {same}")
    print(f"load average:      {load:.2f}")
    print(
        f"control:           {control:6.2f}x  (pure-Python loop on {args.workers} processes now: "
        "the speed-up the cores allow)"
    )


if __name__ == "__main__":
    main()
