"""The Gymnasium env: one step is one whole simulated episode of a scenario.

``reset(seed=...)`` returns the scenario's context (start, goal, duration of each optimised
task); ``step(action)`` maps the normalised action to DMP parameters, simulates the episode and
returns ``reward = -J`` with ``terminated=True``. Use ``gymnasium.make("MTOF-Configuration-v2")``
(ids registered on ``import mtof_gym``).
"""

from __future__ import annotations

import dataclasses
import functools
import time
import warnings
from collections.abc import Mapping, Sequence

import gymnasium as gym
import numpy as np

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.cost import (
    FAILURE_PENALTY,
    GOAL_WEIGHT,
    LEGACY_DEFAULT_COST,
    auto_threshold,
    check_cost,
)
from mtof_gym.defaults import DEFAULT_MARGIN
from mtof_gym.episode import EpisodeResult, EpisodeRunner
from mtof_gym.errors import InvalidArgument, OutdatedScenarioWarning
from mtof_gym.scenarios.files import load_scenario
from mtof_gym.scenarios.scenario import Scenario, TaskSpec
from mtof_gym.sim.simulator import SimulationConfig
from mtof_gym.tasks.dmp import DEFAULT_N_BASIS, PARAM_GROUPS
from mtof_gym.tasks.params import ParameterSpace

__all__ = ["MultiTaskEnv", "scenario_env", "shipped_env", "vector_env"]

_OBS_BOUND = 10.0  # [m] / [s]: observation box, far beyond any reachable context


class MultiTaskEnv(gym.Env):
    """A set of simultaneous whole-body tasks on a simulated humanoid, as a one-step episode.

    Args:
        scenario: a shipped scenario id (e.g. "MTOF-Configuration-v2"), a TOML file path, or a
            :class:`~mtof_gym.scenarios.scenario.Scenario`.
        render_mode: None or "rgb_array" (offscreen MuJoCo render of the last episode's end).
        control_period: QP period [s].
        physics_dt: MuJoCo step [s].
        settle: settle time before the motion [s].
        hand_kp: hand task stiffness [1/s^2].
        regularisation: "damping", "posture" or "torque" (see ``ControllerConfig``).
        controller_options: further ``ControllerConfig`` fields (unknown keys raise).
        goal_weight: w of eq. 10.
        failure_penalty: cost added to an episode that ends early (fall, failed QP).
        deactivation: override the scenario's task deactivation (None: keep the scenario's).
        deactivation_margin: override the scenario's margin [m] (None: keep).
        param_groups: DMP parameter groups in the action, a subset of ("a", "b", "c", "sigma2").
        n_basis: kernels per DMP dimension.
        goal_noise: half-width [m] of a uniform box around each optimised goal, sampled at
            each reset from the env's seeded RNG (0: fixed goals; for contextual / RL use).
        cost: the cost's terms and weights, term name -> weight (see
            :data:`~mtof_gym.cost.COST_TERMS`; None: the scenario's ``[cost]`` table, by default
            eq. 10 alone). ``info["cost_terms"]`` has each term's unweighted value.
        record: put the per-tick :class:`~mtof_gym.sim.simulator.Recording` and the episode's wall
            time in ``info`` (``last_wall_time`` always holds the latter).
        render_size: (width, height) of rendered frames [px].
        instance: which of the scenario's seeded instances (1: the shipped goals; k > 1: every
            optimised goal moved within the scenario's instance radius, chosen by k alone; see
            :meth:`~mtof_gym.scenarios.Scenario.instance`).
        compatibility: report ``info["compatible"]``, the cost against the scenario's "auto"
            threshold (each optimised task alone, fitted reaches: one episode per task the first
            time a set of goals is stepped); False leaves it None and skips those episodes.
    """

    metadata = {"render_modes": ["rgb_array", "rgb_array_list"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        scenario: str | Scenario,
        render_mode: str | None = None,
        *,
        control_period: float = SimulationConfig.control_period,
        physics_dt: float = SimulationConfig.physics_dt,
        settle: float = SimulationConfig.settle,
        hand_kp: float = ControllerConfig.hand_kp,
        regularisation: str = ControllerConfig.regularisation,
        controller_options: dict | None = None,
        goal_weight: float = GOAL_WEIGHT,
        failure_penalty: float = FAILURE_PENALTY,
        deactivation: bool | None = None,
        deactivation_margin: float | None = None,
        param_groups: Sequence[str] = PARAM_GROUPS,
        n_basis: int = DEFAULT_N_BASIS,
        goal_noise: float = 0.0,
        cost: Mapping[str, float] | None = None,
        record: bool = False,
        render_size: tuple[int, int] = (480, 360),
        instance: int = 1,
        compatibility: bool = True,
    ) -> None:
        if isinstance(instance, bool) or not isinstance(instance, int) or instance < 1:
            raise InvalidArgument(
                f"instance={instance!r}: expected an integer >= 1 (1: the shipped one)"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidArgument(
                f"render_mode={render_mode!r}; expected None or one of "
                f"{self.metadata['render_modes']}"
            )
        if not (np.isfinite(goal_noise) and goal_noise >= 0):
            raise InvalidArgument(f"goal_noise={goal_noise!r} must be a finite distance >= 0 [m]")
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        sc = _variant(sc, deactivation, deactivation_margin, cost, instance)
        options = dict(controller_options or {})
        options.update(hand_kp=float(hand_kp), regularisation=regularisation)
        self.render_mode = render_mode
        self.render_size = tuple(render_size)
        self.record = bool(record)
        self.goal_noise = float(goal_noise)
        self.base_scenario = sc
        self.runner = EpisodeRunner(
            sc,
            controller=ControllerConfig.from_dict(options),
            simulation=SimulationConfig(
                physics_dt=physics_dt, control_period=control_period, settle=settle
            ),
            n_basis=n_basis,
            goal_weight=goal_weight,
            failure_penalty=failure_penalty,
        )
        self._optimised = [i for i, t in enumerate(sc.tasks) if t.optimised]
        self.param_groups = tuple(param_groups)
        self._build_space()
        n_obs = 7 * len(self._optimised)
        self.observation_space = gym.spaces.Box(-_OBS_BOUND, _OBS_BOUND, (n_obs,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self.parameters.dim,), np.float64)
        self.last_result: EpisodeResult | None = None
        self.last_wall_time = 0.0
        self.instance = int(instance)
        self.compatibility = bool(compatibility)
        self._alone: dict[str, EpisodeRunner] = {}
        self._thresholds: dict[bytes, tuple[float, dict[str, float]]] = {}
        self._renderer = None

    @property
    def recommended_sigma(self) -> float:
        """The Gaussian step an optimiser should start with, in action units.

        The largest scale at which at least 90 % of Gaussian actions around 0 still give a
        complete episode (no fall, no failed QP), measured for each shipped scenario by
        ``benchmarks/difficulty.py`` and declared in its file (``recommended_sigma``).
        """
        return self.scenario.recommended_sigma

    # ------------------------------------------------------------------ parameter map
    def _build_space(self) -> None:
        dmps = [self.runner.dmps[i] for i in self._optimised]
        self.parameters = ParameterSpace(dmps, self.param_groups)

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (goals as sampled at the last reset)."""
        return self.runner.scenario

    @property
    def fitted_params(self) -> np.ndarray:
        """Raw DMP parameters of the fitted straight-line reaches (= ``action_to_params(0)``)."""
        return self.parameters.fitted.copy()

    def action_to_params(self, action: np.ndarray) -> np.ndarray:
        """Raw concatenated DMP parameters (dim,) from an action in [-1, 1] (clipped)."""
        return self.parameters.to_raw(np.clip(self._check_action(action), -1.0, 1.0))

    def params_to_action(self, theta: np.ndarray) -> np.ndarray:
        """Action (dim,) for raw DMP parameters (the inverse map; may lie outside [-1, 1])."""
        return self.parameters.to_action(self._check_action(theta, "theta"))

    def _check_action(self, action, name: str = "action") -> np.ndarray:
        arr = np.asarray(action, dtype=float)
        dim = self.parameters.dim
        if arr.shape != (dim,):
            raise InvalidArgument(
                f"{name} has shape {arr.shape}, expected ({dim},): the concatenated DMP "
                f"parameters of {len(self._optimised)} task(s), groups {list(self.param_groups)}"
            )
        if not np.all(np.isfinite(arr)):
            idx = np.flatnonzero(~np.isfinite(arr))[:5].tolist()
            raise InvalidArgument(f"{name} must be finite; non-finite entries at indices {idx}")
        return arr

    # ------------------------------------------------------------------ gym API
    def _observation(self) -> np.ndarray:
        parts = []
        for i in self._optimised:
            task: TaskSpec = self.scenario.tasks[i]
            parts += [self.runner.starts[i], self.runner.goals[i], [task.duration]]
        return np.concatenate(parts).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            unknown = sorted(set(options) - {"goals"})
            if unknown:
                raise InvalidArgument(
                    f"unknown reset option(s) {unknown}; valid options: ['goals']"
                )
        goals = {}
        if self.goal_noise > 0:
            for i in self._optimised:
                t = self.base_scenario.tasks[i]
                noise = self.np_random.uniform(-self.goal_noise, self.goal_noise, 3)
                goals[t.name] = np.asarray(t.goal) + noise
        if options and "goals" in options:
            goals.update({k: np.asarray(v, float) for k, v in options["goals"].items()})
        if goals or self.scenario is not self.base_scenario:
            self.runner.set_scenario(self.base_scenario.with_goals(goals))
            self._build_space()
        return self._observation(), {"scenario": self.scenario.id, "instance": self.instance}

    def step(self, action):
        arr = self._check_action(action)
        clipped = bool(np.any(np.abs(arr) > 1.0))
        theta = self.parameters.to_raw(np.clip(arr, -1.0, 1.0))
        start = time.perf_counter()
        dmps = list(self.runner.dmps)
        for i, dmp in zip(self._optimised, self.parameters.dmps_from_raw(theta), strict=True):
            dmps[i] = dmp
        threshold = self.compatibility_threshold()[0] if self.compatibility else None
        result = self.runner.run(dmps, threshold)
        self.last_result = result
        info = {**result.to_record(), "action_clipped": clipped}
        self.last_wall_time = time.perf_counter() - start
        if self.record:
            # Timings differ run to run, so they only come with the recording: the default info
            # is a pure function of (seed, action), as Gymnasium's determinism check requires.
            info["recording"] = result.recording
            info["wall_time"] = self.last_wall_time
        return self._observation(), -float(result.cost), True, False, info

    def compatibility_threshold(self) -> tuple[float, dict[str, float]]:
        """The "auto" compatibility threshold of the current goals: each optimised task alone
        with the standing task, fitted reaches, the sum of their costs times 1 + the default
        margin (the same episodes as ``mtof optimize --threshold auto``). Cached per goals.

        Returns:
            (threshold, the cost of each task alone)
        """
        key = self.runner.goals.tobytes()
        if key not in self._thresholds:
            alone = {}
            for name, single in self.scenario.alone().items():
                runner = self._alone.get(name)
                if runner is None:
                    runner = self._alone[name] = self.runner.restricted(single)
                else:
                    runner.set_scenario(single)
                alone[name] = runner.run().cost
            self._thresholds[key] = (auto_threshold(alone, DEFAULT_MARGIN), alone)
        return self._thresholds[key]

    def render(self):
        """ "rgb_array": a frame of the last episode's end (of the standing pose before any);
        "rgb_array_list": the last episode's frames at ``metadata["render_fps"]`` (Gymnasium's
        ``RecordVideo`` records a whole episode from them)."""
        if self.render_mode is None:
            return None
        from mtof_gym.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.runner.simulator, *self.render_size)
        if self.render_mode == "rgb_array":
            return self._renderer.frame()
        if self.last_result is None:
            return [self._renderer.frame()]
        rec = self.last_result.recording
        times = np.arange(rec.t[0], rec.t[-1] + 1e-9, 1.0 / self.metadata["render_fps"])
        ticks = np.minimum(np.searchsorted(rec.t, times), rec.n_ticks - 1)
        return [self._renderer.frame(rec.qpos[k]) for k in ticks]

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _variant(sc: Scenario, deactivation, margin, cost, instance: int) -> Scenario:
    """The scenario with the env's overrides: deactivation, its margin, the cost, the instance."""
    if deactivation is not None or margin is not None:
        sc = dataclasses.replace(
            sc,
            deactivation=sc.deactivation if deactivation is None else bool(deactivation),
            deactivation_margin=sc.deactivation_margin if margin is None else float(margin),
        )
    if cost is not None:
        sc = dataclasses.replace(sc, cost=tuple(check_cost(cost, "cost").items()))
    return sc.instance(instance)


def shipped_env(env_id: str, **kwargs) -> MultiTaskEnv:
    """The entry point of a shipped scenario's id: its own scenario, never another.

    Raises:
        ValueError: ``scenario=`` given (the id would then name a scenario it does not run).
    """
    if "scenario" in kwargs:
        raise InvalidArgument(
            f"{env_id} runs its own scenario and takes no scenario={kwargs['scenario']!r}; "
            "use gymnasium.make('MTOF-Scenario-v1', scenario=...) for a scenario file or object"
        )
    from mtof_gym.registration import latest_version

    newest = latest_version(env_id)
    if newest != env_id:
        warnings.warn(
            f"{env_id} is kept at its last definition; {newest} is its current version "
            '(CHANGELOG.md, "Environments")',
            OutdatedScenarioWarning,
            stacklevel=2,
        )
    return MultiTaskEnv(env_id, **kwargs)


def scenario_env(scenario: str | Scenario | None = None, **kwargs) -> MultiTaskEnv:
    """The entry point of "MTOF-Scenario-v1": the scenario file (or object) it is given.

    A file without a ``[cost]`` table gets :data:`~mtof_gym.cost.DEFAULT_COST`.

    Raises:
        ValueError: no ``scenario=``.
    """
    if scenario is None:
        raise InvalidArgument(
            "MTOF-Scenario-v1 needs scenario= a scenario TOML file or a Scenario; the shipped "
            "scenarios have ids of their own (mtof list)"
        )
    return MultiTaskEnv(scenario, **kwargs)


def legacy_scenario_env(scenario: str | Scenario | None = None, **kwargs) -> MultiTaskEnv:
    """The entry point of "MTOF-Scenario-v1", kept at its last definition: as
    "MTOF-Scenario-v1", but a file without a ``[cost]`` table gets eq. 10 alone
    (:data:`~mtof_gym.cost.LEGACY_DEFAULT_COST`), as before v2. Warns that v1 exists.

    Raises:
        ValueError: no ``scenario=``.
    """
    if scenario is None:
        raise InvalidArgument(
            "MTOF-Scenario-v0 needs scenario= a scenario TOML file or a Scenario; the shipped "
            "scenarios have ids of their own (mtof list)"
        )
    warnings.warn(
        "MTOF-Scenario-v0 is kept at its last definition (a file without a [cost] table costs "
        'eq. 10 alone); MTOF-Scenario-v1 is its current version (CHANGELOG.md, "Environments")',
        OutdatedScenarioWarning,
        stacklevel=2,
    )
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, default_cost=LEGACY_DEFAULT_COST)
    return MultiTaskEnv(scenario, **kwargs)


#: How ``gymnasium.make_vec(id, n)`` vectorises by default: in one process ("sync") or one
#: process per env ("async").
VECTORIZATIONS = ("sync", "async")


def vector_env(
    num_envs: int = 1,
    *,
    vectorization: str = "sync",
    autoreset_mode: str | gym.vector.AutoresetMode = gym.vector.AutoresetMode.SAME_STEP,
    **kwargs,
) -> gym.vector.VectorEnv:
    """The vector entry point of every id: ``gymnasium.make_vec(id, n)`` steps a whole episode in
    each of its ``n`` envs at every call.

    A one-step episode under Gymnasium's default autoreset ("next step") would spend every second
    vector step on resets (rewards 0, nothing terminated); here the envs reset in the same step
    that ends their episode.

    Args:
        num_envs: envs in the vector.
        vectorization: "sync" (one process) or "async" (a process per env), passed as
            ``gymnasium.make_vec(id, n, vectorization="async")``.
        autoreset_mode: Gymnasium's autoreset mode (default "same step").
        **kwargs: the env's options (those of :class:`MultiTaskEnv`).
    """
    if vectorization not in VECTORIZATIONS:
        raise InvalidArgument(
            f"vectorization={vectorization!r}; expected one of {list(VECTORIZATIONS)}"
        )
    make = shipped_env if "env_id" in kwargs else scenario_env
    fns = [functools.partial(make, **kwargs) for _ in range(int(num_envs))]
    cls = gym.vector.SyncVectorEnv if vectorization == "sync" else gym.vector.AsyncVectorEnv
    return cls(fns, autoreset_mode=gym.vector.AutoresetMode(autoreset_mode))
