"""Speed of one episode of the configuration scenario, measured in one run (ratios, not timings
to compare across machines).

Prints the time per control tick split into QP solve (placo), physics steps (MuJoCo) and Python
glue (state conversion, references, recording), the DMP rollout time as a share of an episode,
and the episode's wall time as a fraction of its simulated time. Targets: glue <= 25% of a tick,
an episode >= 3x faster than real time on one core.

    python benchmarks/speed.py [--episodes 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mtof_gym.episode import EpisodeRunner  # noqa: E402
from mtof_gym.scenario import load_scenario  # noqa: E402


def measure(env_id: str = "MTOF-Configuration-v0", episodes: int = 3) -> dict:
    runner = EpisodeRunner(load_scenario(env_id))
    runner.run()  # warm-up: first-call allocations, caches
    rows = []
    for _ in range(episodes):
        t0 = time.perf_counter()
        refs = runner.references(runner.dmps)
        t_dmp = time.perf_counter() - t0
        result = runner.run()
        rec = result.recording
        rows.append({"dmp": t_dmp, "wall": rec.wall_time, **rec.timing, "ticks": rec.n_ticks})
    del refs
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    sim_cfg = runner.simulator.config
    simulated = med["ticks"] * sim_cfg.control_period
    tick = med["wall"] / med["ticks"]
    return {
        "scenario": env_id,
        "episodes": episodes,
        "ticks_per_episode": int(med["ticks"]),
        "control_period_s": sim_cfg.control_period,
        "physics_dt_s": sim_cfg.physics_dt,
        "tick_ms": tick * 1e3,
        "qp_ms": med["qp"] / med["ticks"] * 1e3,
        "physics_ms": med["physics"] / med["ticks"] * 1e3,
        "glue_ms": med["glue"] / med["ticks"] * 1e3,
        "qp_share": med["qp"] / med["wall"],
        "physics_share": med["physics"] / med["wall"],
        "glue_share": med["glue"] / med["wall"],
        "dmp_rollout_ms": med["dmp"] * 1e3,
        "dmp_share_of_episode": med["dmp"] / (med["wall"] + med["dmp"]),
        "episode_wall_s": med["wall"],
        "episode_simulated_s": simulated,
        "wall_over_simulated": med["wall"] / simulated,
        "faster_than_real_time": simulated / med["wall"],
        "targets": {
            "glue_at_most_25pct": med["glue"] / med["wall"] <= 0.25,
            "at_least_3x_real_time": simulated / med["wall"] >= 3.0,
        },
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON")
    args = p.parse_args(argv)
    res = measure(episodes=args.episodes)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    print(
        f"{res['scenario']}: {res['ticks_per_episode']} control ticks "
        f"({res['control_period_s'] * 1e3:.0f} ms QP, {res['physics_dt_s'] * 1e3:.0f} ms physics)"
    )
    print(
        f"  per tick {res['tick_ms']:.3f} ms = QP {res['qp_ms']:.3f} ({res['qp_share']:.0%}) + "
        f"physics {res['physics_ms']:.3f} ({res['physics_share']:.0%}) + "
        f"glue {res['glue_ms']:.3f} ({res['glue_share']:.0%})"
    )
    print(
        f"  DMP references {res['dmp_rollout_ms']:.2f} ms = {res['dmp_share_of_episode']:.2%} "
        "of an episode"
    )
    print(
        f"  episode {res['episode_wall_s']:.2f} s wall for {res['episode_simulated_s']:.1f} s "
        f"simulated: {res['faster_than_real_time']:.1f}x faster than real time"
    )
    print(f"  targets: {res['targets']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
