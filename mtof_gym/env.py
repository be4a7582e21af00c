"""The Gymnasium env: one step is one whole simulated episode of a scenario.

``reset(seed=...)`` returns the scenario's context (start, goal, duration of each optimised
task); ``step(action)`` maps the normalised action to DMP parameters, simulates the episode and
returns ``reward = -J`` with ``terminated=True``. Use ``gymnasium.make("MTOF-Configuration-v0")``
(ids registered on ``import mtof_gym``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence

import gymnasium as gym
import numpy as np

from mtof_gym.control.controller import ControllerConfig
from mtof_gym.cost import FAILURE_PENALTY, GOAL_WEIGHT, check_cost
from mtof_gym.defaults import DEFAULT_N_BASIS
from mtof_gym.episode import EpisodeResult, EpisodeRunner
from mtof_gym.scenarios.scenario import Scenario, TaskSpec, load_scenario
from mtof_gym.sim.simulator import SimulationConfig
from mtof_gym.tasks.dmp import PARAM_GROUPS
from mtof_gym.tasks.params import ParameterSpace

__all__ = ["MultiTaskEnv", "scenario_env", "shipped_env"]

_OBS_BOUND = 10.0  # [m] / [s]: observation box, far beyond any reachable context


class MultiTaskEnv(gym.Env):
    """A set of simultaneous whole-body tasks on a simulated humanoid, as a one-step episode.

    Args:
        scenario: a shipped scenario id (e.g. "MTOF-Configuration-v0"), a TOML file path, or a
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
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012 (Gymnasium API)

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
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r}; expected None or one of "
                f"{self.metadata['render_modes']}"
            )
        if not (np.isfinite(goal_noise) and goal_noise >= 0):
            raise ValueError(f"goal_noise={goal_noise!r} must be a finite distance >= 0 [m]")
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        if deactivation is not None or deactivation_margin is not None:
            sc = Scenario(
                **{
                    **{f: getattr(sc, f) for f in sc.__dataclass_fields__},
                    "deactivation": sc.deactivation if deactivation is None else deactivation,
                    "deactivation_margin": sc.deactivation_margin
                    if deactivation_margin is None
                    else float(deactivation_margin),
                }
            )
        if cost is not None:
            sc = dataclasses.replace(sc, cost=tuple(check_cost(cost, "cost").items()))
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
        self._renderer = None

    @property
    def recommended_sigma(self) -> float:
        """The Gaussian step an optimiser should start with, in action units.

        The largest scale at which at least 90 % of Gaussian actions around 0 still give a
        complete episode (no fall, no failed QP), measured for each shipped scenario by
        ``benchmarks/action_scale.py`` and declared in its file (``recommended_sigma``).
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
            raise ValueError(
                f"{name} has shape {arr.shape}, expected ({dim},): the concatenated DMP "
                f"parameters of {len(self._optimised)} task(s), groups {list(self.param_groups)}"
            )
        if not np.all(np.isfinite(arr)):
            idx = np.flatnonzero(~np.isfinite(arr))[:5].tolist()
            raise ValueError(f"{name} must be finite; non-finite entries at indices {idx}")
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
                raise ValueError(f"unknown reset option(s) {unknown}; valid options: ['goals']")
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
        return self._observation(), {"scenario": self.scenario.id}

    def step(self, action):
        arr = self._check_action(action)
        clipped = bool(np.any(np.abs(arr) > 1.0))
        theta = self.parameters.to_raw(np.clip(arr, -1.0, 1.0))
        start = time.perf_counter()
        dmps = list(self.runner.dmps)
        for i, dmp in zip(self._optimised, self.parameters.dmps_from_raw(theta), strict=True):
            dmps[i] = dmp
        result = self.runner.run(dmps)
        self.last_result = result
        info = {**result.to_record(), "action_clipped": clipped}
        self.last_wall_time = time.perf_counter() - start
        if self.record:
            # Timings differ run to run, so they only come with the recording: the default info
            # is a pure function of (seed, action), as Gymnasium's determinism check requires.
            info["recording"] = result.recording
            info["wall_time"] = self.last_wall_time
        return self._observation(), -float(result.cost), True, False, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from mtof_gym.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.runner.simulator, *self.render_size)
        return self._renderer.frame()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def shipped_env(env_id: str, **kwargs) -> MultiTaskEnv:
    """The entry point of a shipped scenario's id: its own scenario, never another.

    Raises:
        ValueError: ``scenario=`` given (the id would then name a scenario it does not run).
    """
    if "scenario" in kwargs:
        raise ValueError(
            f"{env_id} runs its own scenario and takes no scenario={kwargs['scenario']!r}; "
            "use gymnasium.make('MTOF-Scenario-v0', scenario=...) for a scenario file or object"
        )
    return MultiTaskEnv(env_id, **kwargs)


def scenario_env(scenario: str | Scenario | None = None, **kwargs) -> MultiTaskEnv:
    """The entry point of "MTOF-Scenario-v0": the scenario file (or object) it is given.

    Raises:
        ValueError: no ``scenario=``.
    """
    if scenario is None:
        raise ValueError(
            "MTOF-Scenario-v0 needs scenario= a scenario TOML file or a Scenario; the shipped "
            "scenarios have ids of their own (mtof list)"
        )
    return MultiTaskEnv(scenario, **kwargs)
