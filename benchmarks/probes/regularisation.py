"""Trade-off of each candidate controller: how well it stands, and what it leaves to the tasks.

For each named variant of ``variants.CONTROLLER_VARIANTS`` (the shipped controller
and the candidates it was chosen against), in one run:

- ``standing``: 10 s of the standing task alone (no hand task), from the standing pose;
- ``hands_held``: 10 s with both palms held where they start;
- ``single_hand``: each hand task of test case 1 alone (the shipped goals): final error, the
  fraction of ticks with a torso joint within 0.02 rad of a stop, the torso's smallest margin to
  its stops at the end, its drift over the last second, QP failures;
- ``interference``: both hands of test case 1 together: whether it ``exists``, i.e. each hand
  alone reaches its goal (``analysis.reached``: a complete episode, < 2 cm) and
  together they interfere (``analysis.interferes``: a complete episode with at least
  one hand > 5 cm away).

Each case reports its episode record (``EpisodeResult.to_record()``: ``fell``,
``waist_height_error`` [m], ``foot_slip`` [m], the torso's margins, ...), ``torso_max_drift``
[rad] (the largest |torso joint(t) - torso joint(0)| over the run) and the final torso angles.
A variant ``stands_still`` when, standing alone and with the palms held, it does not fall and
keeps the torso drift < 0.1 rad, the waist within 1 cm and the foot slip < 5 mm. What the
results showed, and why the shipped variant was chosen, is in ``docs/controller.md``.

    python benchmarks/probes/regularisation.py [--json] [--duration 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys

from analysis import interferes, reached, standing_episode, torso_drift
from variants import CONTROLLER_VARIANTS, SHIPPED_VARIANT

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.episode import EpisodeResult, EpisodeRunner
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.sim.simulator import SimulationConfig


def _summary(result: EpisodeResult) -> dict:
    """An episode's record with the torso's largest drift and its final angles."""
    rec = result.recording
    return {
        **result.to_record(),
        "torso_max_drift": torso_drift(rec),
        "torso_final": dict(
            zip(("pitch", "roll", "yaw"), rec.torso[-1].round(4).tolist(), strict=True)
        ),
    }


def stand(variant: str, hands: tuple[str, ...], duration: float) -> dict:
    """The standing task for ``duration`` [s], with the given palms held where they start.

    Returns:
        :func:`_summary` of the run, and ``hand_drift``: each held palm's final distance from
        its start [m].
    """
    result = standing_episode(
        duration,
        hands,
        controller=ControllerConfig(**CONTROLLER_VARIANTS[variant]),
        simulation=SimulationConfig(settle=0.0),
    )
    out = _summary(result)
    out["hand_drift"] = list(result.final_errors.values())
    return out


def tasks(variant: str, names: tuple[str, ...]) -> dict:
    """Test case 1's hand tasks ``names`` (straight-line reaches) under a variant."""
    sc = load_scenario("MTOF-Configuration-v0").with_tasks(list(names))
    return _summary(
        EpisodeRunner(sc, controller=ControllerConfig(**CONTROLLER_VARIANTS[variant])).run()
    )


def _job(args: tuple) -> dict:
    """One case in a worker: ``("stand", variant, (hands, duration))`` or
    ``("tasks", variant, names)``."""
    kind, variant, arg = args
    if kind == "stand":
        return stand(variant, arg[0], arg[1])
    return tasks(variant, arg)


def main(argv: list[str] | None = None) -> int:
    """Run every case of every variant; print a summary, or with ``--json`` the results."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--duration", type=float, default=10.0, help="standing runs [s]")
    p.add_argument("--variants", nargs="+", default=list(CONTROLLER_VARIANTS))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    unknown = sorted(set(args.variants) - set(CONTROLLER_VARIANTS))
    if unknown:
        p.error(f"unknown variant(s) {unknown}; expected among {list(CONTROLLER_VARIANTS)}")
    cases = {
        "standing": ("stand", ((), args.duration)),
        "hands_held": ("stand", (("left", "right"), args.duration)),
        "left_alone": ("tasks", ("left_hand",)),
        "right_alone": ("tasks", ("right_hand",)),
        "both": ("tasks", ("left_hand", "right_hand")),
    }
    jobs = [(kind, v, arg) for v in args.variants for kind, arg in cases.values()]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        results = iter(pool.map(_job, jobs))
    out: dict = {}
    for v in args.variants:
        r = {case: next(results) for case in cases}
        singles = [r["left_alone"], r["right_alone"]]
        out[v] = {
            "config": CONTROLLER_VARIANTS[v],
            "standing": r["standing"],
            "hands_held": r["hands_held"],
            "single_hand": {"left": r["left_alone"], "right": r["right_alone"]},
            "single_hand_torso_limit_fraction": max(s["torso_limit_fraction"] for s in singles),
            "interference": {
                "both": r["both"],
                "exists": all(reached(s) for s in singles)
                and interferes(r["both"], "configuration"),
            },
        }
        holds = all(
            not out[v][c]["fell"]
            and out[v][c]["torso_max_drift"] < 0.1
            and out[v][c]["waist_height_error"] < 0.01
            and out[v][c]["foot_slip"] < 0.005
            for c in ("standing", "hands_held")
        )
        out[v]["stands_still"] = bool(holds)
    out["shipped"] = SHIPPED_VARIANT
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    for v in args.variants:
        res = out[v]
        for case in ("standing", "hands_held"):
            c = res[case]
            print(
                f"{v:26s} {case:10s} fell={c['fell']!s:5s} waist "
                f"{c['waist_height_error'] * 1000:5.2f} mm slip {c['foot_slip'] * 1000:4.2f} mm"
                f" torso drift {c['torso_max_drift']:.3f} rad"
            )
        for side, c in res["single_hand"].items():
            print(
                f"{'':26s} {side:10s} error {max(c['final_errors'].values()) * 100:5.1f} cm "
                f"at stops {c['torso_limit_fraction']:.2f} end margin "
                f"{c['torso_end_margin']:.3f} rad hold drift {c['hold_drift']:.3f} "
                f"{c['termination_reason'] or ''}"
            )
        both = res["interference"]["both"]["final_errors"]
        print(
            f"{'':26s} both       "
            + " / ".join(f"{e * 100:.1f}" for e in both.values())
            + f" cm, interference {res['interference']['exists']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
