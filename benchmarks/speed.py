"""Speed and memory, measured in one run (ratios, not timings to compare across machines).

- per control tick: QP solve (placo), physics steps (MuJoCo), Python glue (state conversion,
  references, recording), and the Python inside the controller's tick (its torque-rate reference,
  limit avoidance) apart from placo's own calls, and placo's share of the tick; the DMP rollout
  as a share of an episode; the episode's wall time against the robot time it covers (its
  settle included: kept, not simulated, after the first episode) and against its motion alone;
  the settle time spent per rollout; and the tick with the previous QP settings
  (``mtof_gym.defaults.PREVIOUS_QP_SETTINGS``: the same problem as shipped before issue 30),
  measured in alternation in the same run (targets: the tick at least 1.25x faster, the episode
  at least 5.5x faster than real time on an idle 2-core machine).
- the QP per robot (the iCub with test case 1's tasks, the G1 with its configuration's): its
  variables, hard equalities, inequalities and soft rows per source, one solve's time at rest
  and at the end of action 0's episode, and each source's marginal cost (the solve's time less
  that of a controller without the source, at the same state).
- ``--profile``: a pyinstrument profile of one episode (Python frames; time in placo and MuJoCo
  shows as the self time of the frame that calls them).
- ``--throughput``: a population of 8 evaluated serially, on 2 local worker processes and on a
  local Ray instance (if installed): rollouts per second and speed-ups.
- ``--memory N1 N2``: resident memory after N1 and after N2 rollouts in one process (target:
  within 10%).
- ``--versus REV``: the per-tick time of this tree against git revision REV, measured in
  alternation in fresh processes (target for a change to the tick loop: ratio <= 1.05).

    python benchmarks/speed.py [--json] [--episodes 5] [--profile] [--throughput]
        [--memory 100 1000] [--versus REV] [--out benchmarks/results/speed/speed.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from mtof_gym.control.controller import ControllerConfig, WholeBodyController
from mtof_gym.episode import EpisodeRunner
from mtof_gym.robots.assets import assets
from mtof_gym.scenarios.files import load_scenario

SCENARIO = "MTOF-Configuration-v1"


class _Timed:
    """A proxy timing every call of one method of a placo object (the rest passes through)."""

    def __init__(self, target, method: str) -> None:
        self._target, self._method, self.seconds = target, method, 0.0

    def __getattr__(self, name):
        attr = getattr(self._target, name)
        if name != self._method:
            return attr

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return attr(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        return timed

    def __setattr__(self, name, value):
        if name.startswith("_") or name == "seconds":
            object.__setattr__(self, name, value)
        else:
            setattr(self._target, name, value)


def _episode(runner: EpisodeRunner) -> dict:
    t0 = time.perf_counter()
    refs = runner.references(runner.dmps)
    t_dmp = time.perf_counter() - t0
    del refs
    t0 = time.perf_counter()
    rec = runner.run().recording  # references, rollout and scoring
    t_step = time.perf_counter() - t0
    cfg = runner.simulator.config
    # Ticks this rollout simulated: its recording's, less the settle's when it was restored.
    settle = round(cfg.settle / cfg.control_period)
    restored = settle if rec.settle_reused else 0
    return {"dmp": t_dmp, "wall": rec.wall_time, "step": t_step, **rec.timing,
            "ticks": rec.n_ticks - restored,
            "settle_ticks": settle - restored}  # fmt: skip


def placo_share(env_id: str = SCENARIO) -> dict:
    """Of an episode's controller time, the share inside placo's own calls (solve, kinematics)
    and the Python around them, measured through timing proxies on one extra episode."""
    runner = EpisodeRunner(load_scenario(env_id))
    runner.run()
    ctrl = runner.simulator.controller
    solver, robot = _Timed(ctrl.solver, "solve"), _Timed(ctrl.robot, "update_kinematics")
    ctrl.solver, ctrl.robot = solver, robot
    try:
        rec = runner.run().recording
    finally:
        ctrl.solver, ctrl.robot = solver._target, robot._target
    placo = solver.seconds + robot.seconds
    python_in_controller = rec.timing["qp"] - placo
    glue = rec.timing["glue"] + python_in_controller
    return {
        "placo_ms_per_tick": placo / rec.n_ticks * 1e3,
        "controller_python_ms_per_tick": python_in_controller / rec.n_ticks * 1e3,
        "all_python_glue_share": glue / rec.wall_time,
    }


def measure(env_id: str = SCENARIO, episodes: int = 5) -> dict:
    """A control tick split into QP, physics and glue, an episode's wall time against the robot
    time it covers, and the ratio to the previous QP settings (``PREVIOUS_QP_SETTINGS``: the
    same problem as shipped before issue 30); medians over ``episodes``, the two in
    alternation after a warm-up episode each."""
    from mtof_gym.defaults import PREVIOUS_QP_SETTINGS  # not in the trees --versus compares

    scenario = load_scenario(env_id)
    runner = EpisodeRunner(scenario)
    old = EpisodeRunner(scenario, controller=ControllerConfig(**PREVIOUS_QP_SETTINGS))
    runner.run(), old.run()  # warm-up: first-call allocations, caches, the settle kept
    rows, old_rows = [], []
    for _ in range(episodes):
        rows.append(_episode(runner))
        old_rows.append(_episode(old))
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    old_med = {k: float(np.median([r[k] for r in old_rows])) for k in old_rows[0]}
    cfg = runner.simulator.config
    covered = scenario.duration + cfg.settle  # robot time of an episode [s]
    ticks = med["ticks"]  # simulated per rollout (measured: a restored settle is not)
    share = placo_share(env_id)
    out = {
        "scenario": env_id,
        "episodes": episodes,
        "control_period_s": cfg.control_period,
        "physics_dt_s": cfg.physics_dt,
        "ticks_simulated_per_episode": int(ticks),
        "settle_ticks_simulated_per_episode": int(max(r["settle_ticks"] for r in rows)),
        "tick_ms": med["wall"] / ticks * 1e3,
        "qp_ms": med["qp"] / ticks * 1e3,
        "physics_ms": med["physics"] / ticks * 1e3,
        "glue_ms": med["glue"] / ticks * 1e3,
        "qp_share": med["qp"] / med["wall"],
        "physics_share": med["physics"] / med["wall"],
        "glue_share": med["glue"] / med["wall"],
        "placo_share_of_tick": share["placo_ms_per_tick"] / (med["wall"] / ticks * 1e3),
        "dmp_rollout_ms": med["dmp"] * 1e3,
        "dmp_share_of_episode": med["dmp"] / (med["wall"] + med["dmp"]),
        "episode_wall_s": med["wall"],
        "episode_step_wall_s": med["step"],
        "episode_robot_time_s": covered,
        "faster_than_real_time": covered / med["wall"],
        "motion_faster_than_real_time": scenario.duration / med["wall"],
        "previous_qp": {
            "settings": dict(PREVIOUS_QP_SETTINGS),
            "tick_ms": old_med["wall"] / old_med["ticks"] * 1e3,
            "qp_ms": old_med["qp"] / old_med["ticks"] * 1e3,
            "episode_wall_s": old_med["wall"],
            "faster_than_real_time": covered / old_med["wall"],
        },
        **share,
    }
    out["tick_speedup_vs_previous_qp"] = out["previous_qp"]["tick_ms"] / out["tick_ms"]
    out["targets"] = {
        "tick_at_least_1_25x_faster_than_previous_qp": out["tick_speedup_vs_previous_qp"] >= 1.25,
        "faster_than_real_time_at_least_5_5x": out["faster_than_real_time"] >= 5.5,
        "no_settle_time_per_rollout": out["settle_ticks_simulated_per_episode"] == 0,
    }
    return out


def tick_ms(env_id: str = SCENARIO, episodes: int = 5) -> float:
    """The median tick [ms] of the shipped controller over ``episodes`` (after a warm-up),
    with only what every revision of the package has (``--versus`` runs it in each tree)."""
    runner = EpisodeRunner(load_scenario(env_id))
    runner.run()
    rows = [_episode(runner) for _ in range(episodes)]
    return float(np.median([r["wall"] / r["ticks"] for r in rows]) * 1e3)


#: The QP's parts whose cost :func:`qp_anatomy` measures: name -> the ``ControllerConfig``
#: fields of a controller without that part (or, for the two settings, with the other choice).
QP_SOURCES = {
    "torque-rate task": {"torque_cost": 0.0},
    "joint damping task": {"regularisation": "torque"},
    "pelvis orientation task": {"pelvis_weight": 0.0},
    "joint-limit avoidance tasks": {"limit_band": 0.0},
    "joint-limit constraints": {"joint_limits": False, "relax_joint_limits": False},
    "torque-limit constraints": {"torque_limits": False},
    # Negative: the alternative costs more than the shipped choice; positive: it costs less.
    "equalities passed to the QP instead (not admitted)": {"eliminate_equalities": False},
    "contact regularisation 1e-8 (previous)": {"contact_regularisation": 1e-8},
}
#: The robots :func:`qp_anatomy` measures, each through one of its scenarios (for its tasks).
ANATOMY_SCENARIOS = ("MTOF-Configuration-v1", "MTOF-G1-Configuration-v1")


def _qp_size(ctrl: WholeBodyController, n_joints: int) -> dict:
    """The QP placo built at the last solve: variables, hard equalities, inequalities, and the
    soft rows per source (placo's own torque cost counts even at weight 0)."""
    problem, solver = ctrl.solver.problem, ctrl.solver
    soft = {}
    parts = {
        "torque rate": [ctrl._torque.task],
        "joint damping": [ctrl._joints.task],
        "standing (waist, CoM x-y, pelvis)": [
            ctrl._standing.waist, ctrl._standing.com, ctrl._standing.pelvis
        ],
        "scenario tasks": list(ctrl._tasks.tasks.values()),
        "limit avoidance (weight 0 until near a stop)": [e[4] for e in ctrl._limits.entries],
    }  # fmt: skip
    for name, tasks in parts.items():
        soft[name] = int(sum(np.atleast_2d(t.A).shape[0] for t in tasks if t is not None))
    soft["placo's torque cost (weight 0)"] = n_joints
    if ctrl.config.contact_regularisation > 0:
        soft["contact regularisation"] = 12
    return {
        "variables": int(problem.n_variables),
        "hard_equalities": int(problem.n_equalities + problem.determined_variables),
        "equalities_eliminated_by_qr": bool(problem.rewrite_equalities),
        "inequalities": int(problem.n_inequalities),
        "soft_rows": soft,
        "soft_rows_total": int(sum(soft.values())),
        "solver_weight_0_torque_cost": float(solver.torque_cost),
    }


def _solve_us(ctrl: WholeBodyController, n: int) -> float:
    solve = ctrl.solver.solve
    t0 = time.perf_counter()
    for _ in range(n):
        solve(False)
    return (time.perf_counter() - t0) / n * 1e6


def qp_anatomy(rounds: int = 5, solves: int = 400) -> dict:
    """Per robot: the QP's size, the time of one solve at rest and at the end of the
    scenario's action-0 episode (a state with the torso near its stops), and the marginal
    cost of each source of :data:`QP_SOURCES` (the shipped solve's time less that of a
    controller without it, at the same state; medians over ``rounds`` in alternation)."""
    out = {}
    for env_id in ANATOMY_SCENARIOS:
        try:
            scenario = load_scenario(env_id)
            robot = assets(scenario.robot)
        except Exception as exc:  # the G1's model is an optional extra
            out[env_id] = {"error": str(exc).splitlines()[0]}
            continue
        tasks = tuple(t.key for t in scenario.tasks)
        runner = EpisodeRunner(scenario)
        runner.run()
        end = runner.simulator.controller
        states = {
            "rest": (robot.q0.copy(), np.zeros(end.robot.model.nv)),
            "end_of_action_0": (end._state.q.copy(), end._state.qd.copy()),
        }
        variants = {"shipped": ControllerConfig(), **{
            name: ControllerConfig(**fields) for name, fields in QP_SOURCES.items()
        }}  # fmt: skip
        result = {"robot": scenario.robot, "tasks": list(tasks)}
        for state, (q, v) in states.items():
            ctrls = {}
            for name, config in variants.items():
                period = runner.simulator.config.control_period
                ctrl = WholeBodyController(robot, config, tasks, period)
                ctrl.reset(robot.q0.copy(), np.zeros_like(v))
                ctrl.restart_from(q, v)
                ctrls[name] = ctrl
            times = {name: [] for name in ctrls}
            for _ in range(rounds):
                for name, ctrl in ctrls.items():
                    times[name].append(_solve_us(ctrl, solves))
            med = {name: float(np.median(t)) for name, t in times.items()}
            result[state] = {
                "solve_us": med["shipped"],
                "marginal_cost_us": {name: med["shipped"] - med[name] for name in QP_SOURCES},
            }
            if state == "rest":
                result["size"] = _qp_size(ctrls["shipped"], len(robot.joint_names))
        out[env_id] = result
    return out


def profile(env_id: str = SCENARIO) -> str:
    """pyinstrument's text profile of one episode (after a warm-up)."""
    from pyinstrument import Profiler

    runner = EpisodeRunner(load_scenario(env_id))
    runner.run()
    profiler = Profiler(interval=0.0002)
    profiler.start()
    runner.run()
    profiler.stop()
    return profiler.output_text(unicode=False, color=False, show_all=True)


def throughput(env_id: str = SCENARIO, population: int = 8) -> dict:
    """Rollouts per second of one population, serial, on 2 processes and on Ray (if installed),
    the speed-ups and whether the costs equal the serial ones."""
    from mtof_gym.run.backends import make_evaluator
    from mtof_gym.run.evaluators import EnvSpec

    rng = np.random.default_rng(0)
    actions = list(np.clip(rng.normal(0.0, 0.05, (population, 120)), -1, 1))
    out = {"population": population}
    costs = {}
    for name, backend, workers in (
        ("serial", "serial", None),
        ("process_2", "process", 2),
        ("ray_2", "ray", 2),
    ):
        try:
            ev = make_evaluator(backend, EnvSpec(env_id, {}), workers=workers)
        except Exception as exc:  # e.g. ray not installed
            out[name] = {"error": str(exc).splitlines()[0]}
            continue
        with ev:
            ev.map(actions[:2])  # warm-up: workers build their envs
            t0 = time.perf_counter()
            records = ev.map(actions)
            dt = time.perf_counter() - t0
        costs[name] = [r["cost"] for r in records]
        out[name] = {"seconds": dt, "rollouts_per_second": population / dt}
    for name in ("process_2", "ray_2"):
        if "seconds" in out.get(name, {}):
            out[name]["speedup_vs_serial"] = out["serial"]["seconds"] / out[name]["seconds"]
            out[name]["same_costs_as_serial"] = costs[name] == costs["serial"]
    return out


def memory(env_id: str = SCENARIO, checkpoints: tuple[int, int] = (100, 1000)) -> dict:
    """Resident memory [MiB] after each number of rollouts of ``checkpoints``, in one process."""
    import resource

    import gymnasium as gym
    import psutil

    env = gym.make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    proc = psutil.Process()
    out = {}
    for k in range(1, max(checkpoints) + 1):
        env.step(np.clip(rng.normal(0.0, 0.05, env.action_space.shape), -1, 1))
        if k in checkpoints:
            out[f"rss_mb_after_{k}"] = proc.memory_info().rss / 2**20
    out["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    a, b = (out[f"rss_mb_after_{k}"] for k in checkpoints[:2])
    out["rss_growth_ratio"] = b / a
    out["within_10pct"] = b / a <= 1.10
    return out


def versus(baseline: str, rounds: int = 3, episodes: int = 3) -> dict:
    """The per-tick time of this tree against a git revision's, measured in alternation.

    The revision is checked out into a temporary git worktree; each round measures both trees
    (this script's :func:`measure`, in a fresh process each, the revision's package first on
    ``PYTHONPATH``), so machine noise hits both alike. Returns the medians and their ratio.
    """
    import subprocess
    import tempfile

    repo = Path(__file__).resolve().parents[1]
    rev = subprocess.run(
        ["git", "-C", str(repo), "rev-parse", "--short", baseline],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    ticks: dict[str, list[float]] = {"baseline": [], "current": []}
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "-C", str(repo), "worktree", "add", "--detach", "-q", str(tree), rev],
            check=True,
        )
        try:
            for _ in range(rounds):
                for name, root in (("baseline", tree), ("current", repo)):
                    env = {**os.environ, "PYTHONPATH": str(root)}
                    out = subprocess.run(
                        [sys.executable, __file__, "--tick-only", "--episodes", str(episodes)],
                        capture_output=True, text=True, check=True, env=env,
                    ).stdout  # fmt: skip
                    ticks[name].append(json.loads(out)["tick_ms"])
        finally:
            subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force", str(tree)])
    base, cur = (float(np.median(ticks[k])) for k in ("baseline", "current"))
    return {
        "baseline": rev,
        "rounds": rounds,
        "tick_ms": ticks,
        "median_tick_ms": {"baseline": base, "current": cur},
        "ratio": cur / base,
        "within_5pct": cur / base <= 1.05,
    }


def main(argv: list[str] | None = None) -> int:
    """Measure; print the figures, or with ``--json`` the results."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--profile", action="store_true", help="a pyinstrument profile of an episode")
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON")
    p.add_argument("--throughput", action="store_true", help="population throughput, 1/2/Ray")
    p.add_argument(
        "--memory",
        type=int,
        nargs=2,
        metavar=("N1", "N2"),
        default=None,
        help="RSS after N1 and N2 rollouts in one process",
    )
    p.add_argument(
        "--versus",
        metavar="REV",
        help="also the per-tick time against git revision REV, in alternation (ratio)",
    )
    p.add_argument(
        "--tick-only",
        action="store_true",
        help="print only the shipped tick as JSON (what --versus runs in each tree)",
    )
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes {args.episodes}: expected an integer >= 1")
    if args.tick_only:
        print(json.dumps({"tick_ms": tick_ms(episodes=args.episodes)}))
        return 0
    res = measure(episodes=args.episodes)
    res["qp_anatomy"] = qp_anatomy()
    if args.profile:
        res["profile"] = profile()
    if args.versus:
        res["versus"] = versus(args.versus, episodes=args.episodes)
    if args.throughput:
        res["throughput"] = throughput()
    if args.memory:
        res["memory"] = memory(checkpoints=tuple(args.memory))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    prev = res["previous_qp"]
    print(
        f"{res['scenario']}: {res['ticks_simulated_per_episode']} control ticks simulated "
        f"({res['control_period_s'] * 1e3:.0f} ms QP, {res['physics_dt_s'] * 1e3:.0f} ms physics,"
        " the settle restored)"
    )
    print(
        f"  tick {res['tick_ms']:.3f} ms against {prev['tick_ms']:.3f} ms with the previous QP "
        f"settings: {res['tick_speedup_vs_previous_qp']:.2f}x faster (target 1.25x)"
    )
    print(
        f"  per tick {res['tick_ms']:.3f} ms = QP {res['qp_ms']:.3f} ({res['qp_share']:.0%}) + "
        f"physics {res['physics_ms']:.3f} ({res['physics_share']:.0%}) + "
        f"glue {res['glue_ms']:.3f} ({res['glue_share']:.0%}); placo's own calls "
        f"{res['placo_ms_per_tick']:.3f} ms ({res['placo_share_of_tick']:.0%} of the tick); "
        f"all Python around the two libraries {res['all_python_glue_share']:.0%}"
    )
    print(
        f"  episode {res['episode_wall_s']:.2f} s wall for {res['episode_robot_time_s']:.1f} s of "
        f"robot time: {res['faster_than_real_time']:.1f}x faster than real time (target 5.5x; "
        f"previous QP settings {prev['faster_than_real_time']:.1f}x; "
        f"{res['motion_faster_than_real_time']:.1f}x its motion alone); with references and "
        f"scoring {res['episode_step_wall_s']:.2f} s; DMP references {res['dmp_rollout_ms']:.2f} ms"
    )
    for env_id, a in res["qp_anatomy"].items():
        if "error" in a:
            print(f"  QP of {env_id}: not measured ({a['error']})")
            continue
        size = a["size"]
        rows = ", ".join(f"{k} {n}" for k, n in size["soft_rows"].items())
        print(
            f"  QP of {a['robot']} ({env_id}'s tasks): {size['variables']} variables, "
            f"{size['hard_equalities']} hard equalities, {size['inequalities']} inequalities, "
            f"{size['soft_rows_total']} soft rows ({rows})"
        )
        for state in ("rest", "end_of_action_0"):
            costs = ", ".join(f"{k} {us:+.0f}" for k, us in a[state]["marginal_cost_us"].items())
            print(f"    solve at {state}: {a[state]['solve_us']:.0f} us; each source [us]: {costs}")
    if "profile" in res:
        print(res["profile"])
    print(f"  targets: {res['targets']}")
    for key in ("throughput", "memory", "versus"):
        if key in res:
            print(f"  {key}: {json.dumps(res[key], indent=None)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
