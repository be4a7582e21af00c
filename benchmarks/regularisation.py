"""Trade-off of the joint-space regularisation (SPEC section 3): how well the robot stands.

For each candidate regularisation of ``find_goals.REGULARISATIONS``, runs 10 s of the standing
task alone (no hand task) and 10 s with both palms held where they start, and reports the waist
height error, foot slip, and the torso angles at the end (drift of the free joints). Whether
configuration interference exists under each choice is what ``find_goals.py`` measures.

    python benchmarks/regularisation.py [--duration 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from find_goals import REGULARISATIONS, controller_config  # noqa: E402

from mtof_gym.robot import assets  # noqa: E402
from mtof_gym.simulation import SimulationConfig, Simulator  # noqa: E402


def stand(reg: str, hands: tuple[str, ...], duration: float) -> dict:
    sim = Simulator(
        assets(), hands, controller=controller_config(reg), config=SimulationConfig(settle=0.0)
    )
    n = sim.n_ticks(duration)
    refs = np.zeros((len(hands), n, 3, 3))
    refs[:, :, 0, :] = sim.hand_start[:, None, :]
    rec = sim.rollout(refs)
    return {
        "fell": rec.fell,
        "waist_height_error": float(np.abs(rec.waist[:, 2] - rec.waist[0, 2]).max()),
        "foot_slip": float(np.linalg.norm(rec.feet[:, :, :2] - rec.feet[:, :1, :2], axis=2).max()),
        "torso_final": dict(
            zip(("pitch", "roll", "yaw"), rec.torso[-1].round(4).tolist(), strict=True)
        ),
        "hand_drift": [
            float(np.linalg.norm(rec.position[i, -1] - sim.hand_start[i]))
            for i in range(len(hands))
        ],
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    out = {
        reg: {
            "standing": stand(reg, (), args.duration),
            "hands_held": stand(reg, ("left", "right"), args.duration),
        }
        for reg in REGULARISATIONS
    }
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    for reg, res in out.items():
        for case, r in res.items():
            print(
                f"{reg:18s} {case:10s} fell={r['fell']!s:5s} waist "
                f"{r['waist_height_error'] * 1000:5.1f} mm slip {r['foot_slip'] * 1000:4.1f} mm"
                f" torso {r['torso_final']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
