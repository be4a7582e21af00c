"""The feet: hard frame tasks holding the initial contact poses, each carrying a planar contact
(unilateral, friction-coned, the sole's rectangle as centre-of-pressure bounds)."""

from __future__ import annotations

from contextlib import contextmanager

from mtof_gym.control.config import ControllerConfig
from mtof_gym.robots.assets import RobotAssets

__all__ = ["Feet"]


class Feet:
    """Both foot tasks and their contacts (damping-only unless ``feet_kp``)."""

    def __init__(self, solver, placo_robot, robot: RobotAssets, config: ControllerConfig) -> None:
        self._robot = placo_robot
        self._frames = robot.contact_frames
        self.tasks: dict[str, tuple] = {}
        for side, contact in robot.contacts.items():
            frame = contact.frame
            task = solver.add_frame_task(frame, placo_robot.get_T_world_frame(frame))
            if config.feet_weight is None:
                task.configure(f"{side}_foot", "hard", 1.0, 1.0)
            else:
                task.configure(f"{side}_foot", "soft", config.feet_weight, config.feet_weight)
            task.position().kp = config.feet_kp
            task.orientation().kp = config.feet_kp
            patch = solver.add_planar_contact(task)
            patch.length, patch.width, patch.mu = contact.length, contact.width, config.friction
            patch.weight_forces = config.contact_regularisation
            patch.weight_moments = config.contact_regularisation
            self.tasks[side] = (task, patch)

    def reset(self) -> None:
        """Hold each foot where it is now."""
        for side, (task, _) in self.tasks.items():
            task.T_world_frame = self._robot.get_T_world_frame(self._frames[side])

    def positions(self) -> list:
        """Each foot contact frame's position (3,) [m], left then right."""
        return [self._robot.get_T_world_frame(self._frames[s])[:3, 3] for s in self.tasks]

    @contextmanager
    def relaxed(self):
        """Friction cones and centre-of-pressure bounds made loose, normal force signed, for the
        ``with`` block (a failure diagnosis), then put back."""
        saved = [(p.mu, p.length, p.width, p.unilateral) for _, p in self.tasks.values()]
        for _, patch in self.tasks.values():
            patch.mu, patch.length, patch.width = 1e3, 1e2, 1e2
            patch.unilateral = False
        try:
            yield
        finally:
            for (_, patch), values in zip(self.tasks.values(), saved, strict=True):
                patch.mu, patch.length, patch.width, patch.unilateral = values
