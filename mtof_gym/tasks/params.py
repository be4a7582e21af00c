"""The optimiser's parameter space: the concatenated DMP parameters and the normalised action map.

theta (raw) is the concatenation over optimised DMPs, in scenario order, of each DMP's chosen
groups (the parameter order of :mod:`mtof_gym.tasks.dmp`: per output dimension a, b, c, sigma2, each
n_basis values). The env's action lives in ``[-1, 1]^dim`` and maps to theta by a per-group
affine map around the fitted values (action 0 = the fitted straight-line reaches):

- slopes a and offsets b: ``fitted + action * F_d``, with F_d = 4 max(max_t |f_target_d|,
  K |g_d - y0_d|, K * 0.05 m): the forcing term can cancel the spring's pull on the whole
  amplitude and then some, so that a hand can wait about half its duration before it moves
  (docs/model.md, "Action map");
- centres c: ``fitted + action * spacing`` (kernel spacing in phase), clipped to [0, 1];
- widths sigma2: ``fitted * (1 + 0.9 action)``, i.e. within [0.1, 1.9] x fitted, always > 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mtof_gym.tasks.dmp import DMP, PARAM_GROUPS, STIFFNESS

__all__ = ["ParameterSpace"]

_WIDTH_RANGE = 0.9
#: a, b range in units of the larger of the fitted forcing term and the spring pull K |g - y0|:
#: a DMP fitted to "wait half the duration, then reach" needs |action| of about 0.9 here.
_FORCING_RANGE = 4.0
_MIN_AMPLITUDE = 0.05  # [m] floor of the amplitude used to scale a and b


class ParameterSpace:
    """Flat parameter vector of a list of DMPs, with the normalised action map.

    Args:
        dmps: the fitted DMPs of the optimised tasks, in order.
        groups: parameter groups to optimise, a subset of ("a", "b", "c", "sigma2").
    """

    def __init__(self, dmps: Sequence[DMP], groups: Sequence[str] = PARAM_GROUPS) -> None:
        groups = tuple(groups)
        unknown = [g for g in groups if g not in PARAM_GROUPS]
        if unknown or not groups:
            raise ValueError(
                f"param_groups={list(groups)!r}: expected a non-empty subset of "
                f"{list(PARAM_GROUPS)}"
            )
        self.groups = tuple(g for g in PARAM_GROUPS if g in groups)  # canonical order
        self.dmps = tuple(dmps)
        self.sizes = [d.n_params(self.groups) for d in self.dmps]
        self.fitted = np.concatenate([d.get_params(self.groups) for d in self.dmps])
        self.labels = np.concatenate([d.param_group_labels(self.groups) for d in self.dmps])
        self.scale = np.concatenate([self._scales(d) for d in self.dmps])
        self.dim = int(self.fitted.size)

    def _scales(self, dmp: DMP) -> np.ndarray:
        ts = np.linspace(0.0, dmp.tau, 200)
        amplitude = np.maximum(np.abs(dmp.goal - dmp.y0), _MIN_AMPLITUDE)  # (n_dims,)
        force = np.abs(dmp.forcing_function(dmp.phase(ts))).max(axis=0)  # (n_dims,)
        forcing = _FORCING_RANGE * np.maximum(force, STIFFNESS * amplitude)  # (n_dims,)
        spacing = 1.0 / max(dmp.n_basis - 1, 1)
        per_group = {
            "a": lambda d: np.full(dmp.n_basis, forcing[d]),
            "b": lambda d: np.full(dmp.n_basis, forcing[d]),
            "c": lambda d: np.full(dmp.n_basis, spacing),
            "sigma2": lambda d: _WIDTH_RANGE * dmp.sigma2[d],
        }
        return np.concatenate([per_group[g](d) for d in range(dmp.n_dims) for g in self.groups])

    def to_raw(self, action: np.ndarray) -> np.ndarray:
        """Raw DMP parameters (dim,) from an action (dim,) in [-1, 1] (clip it first)."""
        theta = self.fitted + np.asarray(action, float) * self.scale
        c = self.labels == "c"
        theta[c] = np.clip(theta[c], 0.0, 1.0)
        return theta

    def to_action(self, theta: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_raw` (exact for centres inside [0, 1])."""
        return (np.asarray(theta, float) - self.fitted) / self.scale

    def dmps_from_raw(self, theta: np.ndarray) -> tuple[DMP, ...]:
        """The DMPs with their chosen groups replaced by the slices of ``theta`` (dim,)."""
        theta = np.asarray(theta, float)
        if theta.shape != (self.dim,):
            raise ValueError(f"theta has shape {theta.shape}, expected ({self.dim},)")
        out, start = [], 0
        for dmp, size in zip(self.dmps, self.sizes, strict=True):
            out.append(dmp.with_params(theta[start : start + size], groups=self.groups))
            start += size
        return tuple(out)
