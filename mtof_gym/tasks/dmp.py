"""Dynamical Movement Primitive: the Kulvicius-2012 "joining" DMP (as in DmpBbo) and its LWR fit.

One :class:`DMP` drives one task of ``n_dims`` output dimensions (3 for a hand position). Every
subsystem is time-scaled by the duration ``tau`` [s] (docs/model.md, "Dynamical Movement
Primitive"):

- spring-damper: ``yd = z / tau``, ``zd = (K (y_g - y) - D z + v f(x)) / tau``, ``D = 20``,
  ``K = D^2 / 4`` (critical damping);
- delayed goal: ``y_gd = alpha_g (g - y_g) / tau``, ``y_g(0) = y0``, ``alpha_g = 15``;
- phase: ``xd = 1 / tau``, ``x(0) = 0``, held at 1 after ``t = tau``;
- gating: ``vd = r v (1 - v / v_max)``, ``v(0) = 1``, ``v_max = 1 + d``, ``v(tau) = 0.1``;
- forcing term per dimension: ``f(x) = sum_i phi_i(x) (a_i x + b_i)`` with normalised Gaussian
  kernels ``phi_i = psi_i / sum_j psi_j``, ``psi_i = exp(-(x - c_i)^2 / (2 sigma2_i))``.

Goal, phase and gating have closed forms in t. Given them, the spring-damper is a linear
time-invariant system ``s' = A s + B u(t)`` on ``s = (y, yd)`` driven by the known input
``u = (K y_g + v f(x)) / tau^2``; :meth:`DMP.rollout` discretises it exactly (closed-form matrix
exponential, first-order hold of ``u`` between samples of an internal grid no coarser than
``tau / 2000``) and runs the recursion with :func:`scipy.signal.lfilter`, so the cost per tick
is a few C-level operations and no Python loop runs per tick.

Parameter order: per output dimension the groups ``[a, b, c, sigma2]`` (:data:`PARAM_GROUPS`),
each of ``n_basis`` values; a DMP's flat vector is the concatenation over its dimensions. Every
flat vector of this package (a selection of groups too) uses this order.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from mtof_gym.tasks.arrays import (
    as_float_array,
    check_groups,
    check_n_basis,
    fmt_shape,
    positive_duration,
    times,
    to_float,
)
from mtof_gym.tasks.kernels import default_kernels, normalised_kernels

__all__ = [
    "ALPHA_GOAL",
    "DAMPING",
    "DEFAULT_N_BASIS",
    "DMP",
    "GATING_D",
    "GATING_RATIO",
    "PARAM_GROUPS",
    "STIFFNESS",
]

DAMPING: float = 20.0
"""Spring-damper damping coefficient D (dimensionless, time is scaled by tau)."""
STIFFNESS: float = DAMPING**2 / 4.0
"""Spring constant K = D^2 / 4 = 100: critical damping."""
ALPHA_GOAL: float = 15.0
"""Time constant of the delayed-goal system."""
GATING_RATIO: float = 0.1
"""Value of the gating term v at t = tau (DmpBbo's ``y_tau_0_ratio``)."""
GATING_D: float = 1e-6
"""Logistic gating: v_max = 1 + d."""
DEFAULT_N_BASIS: int = 5
"""Kernels per output dimension of a fitted DMP (also the env's default ``n_basis``)."""
PARAM_GROUPS: tuple[str, ...] = ("a", "b", "c", "sigma2")
"""The parameter order: slopes, offsets, centres, widths (variances), per output dimension."""

_V_MAX = 1.0 + GATING_D
# Logistic growth rate (negative: decay) such that v(tau) = GATING_RATIO; times tau.
_R_TAU = -math.log(((1.0 + GATING_D) / GATING_RATIO - 1.0) / GATING_D)
# The internal integration grid is at least this fine: the first-order hold of the input then
# changes a rollout by far less than 1e-4 of its range (see tests/tasks/test_dmp.py).
_STEPS_PER_TAU = 2000
# Power-series terms of the first-order-hold integrals (|lam step| <= 0.005).
_SERIES_TERMS = 12
# Sample times closer than this fraction of the grid step to a grid point are taken on it.
_GRID_SNAP = 1e-9

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class DMP:
    """An immutable n-dimensional DMP; every array is stored as a read-only copy.

    Attributes:
        tau: duration of the movement [s].
        y0: start position, shape (n_dims,).
        goal: goal position g, shape (n_dims,).
        a: kernel line slopes, shape (n_dims, n_basis).
        b: kernel line offsets, shape (n_dims, n_basis).
        c: kernel centres in phase units (x in [0, 1] over the movement), shape (n_dims, n_basis).
        sigma2: kernel variances in phase units squared, > 0, shape (n_dims, n_basis).

    Use :meth:`fit` to learn the forcing term from a demonstration, :meth:`unforced` for a
    plain critically damped move, :meth:`with_params` (or ``dataclasses.replace``) for variants.
    """

    tau: float
    y0: FloatArray
    goal: FloatArray
    a: FloatArray
    b: FloatArray
    c: FloatArray
    sigma2: FloatArray

    def __post_init__(self) -> None:
        tau = positive_duration("tau", self.tau)
        y0 = to_float("y0", self.y0)
        if y0.ndim != 1 or y0.size == 0:
            raise ValueError(f"y0 has shape {fmt_shape(y0.shape)}, expected (n_dims,) >= (1,)")
        n_dims = y0.size
        y0 = as_float_array("y0", y0, (n_dims,), "(n_dims,)")
        goal = as_float_array("goal", self.goal, (n_dims,), "(n_dims,) like y0")
        a = to_float("a", self.a)
        if a.ndim != 2 or a.shape[0] != n_dims or a.shape[1] == 0:
            raise ValueError(
                f"a has shape {fmt_shape(a.shape)}, expected (n_dims, n_basis) = ({n_dims}, "
                "n_basis) with n_basis >= 1"
            )
        shape = a.shape
        what = f"(n_dims, n_basis) = {fmt_shape(shape)} like a"
        arrays = {"tau": tau, "y0": y0, "goal": goal}
        for name in PARAM_GROUPS:
            arrays[name] = as_float_array(name, getattr(self, name), shape, what)
        bad = arrays["sigma2"] <= 0.0
        if bad.any():
            d, i = (int(k) for k in np.argwhere(bad)[0])
            value = float(arrays["sigma2"][d, i])
            raise ValueError(
                f"sigma2 (kernel widths) must be > 0, got {value!r} at dim {d}, basis {i}"
            )
        for name, value in arrays.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ construction
    @classmethod
    def unforced(
        cls, tau: float, y0: ArrayLike, goal: ArrayLike, n_basis: int = DEFAULT_N_BASIS
    ) -> DMP:
        """A DMP with zero forcing term (a = b = 0): a critically damped move from y0 to goal.

        Args:
            tau: duration [s].
            y0: start, shape (n_dims,).
            goal: goal, shape (n_dims,).
            n_basis: number of kernels per dimension (default kernels, zero lines).
        """
        y0 = np.atleast_1d(to_float("y0", y0))
        n_basis = check_n_basis(n_basis)
        centres, sigma2 = default_kernels(n_basis)
        zeros = np.zeros((y0.size, n_basis))
        return cls(tau, y0, goal, zeros, zeros, zeros + centres, zeros + sigma2)

    @classmethod
    def fit(
        cls,
        ts: ArrayLike,
        ys: ArrayLike,
        n_basis: int = DEFAULT_N_BASIS,
        yds: ArrayLike | None = None,
        ydds: ArrayLike | None = None,
    ) -> DMP:
        """Fit a DMP to a demonstration by locally weighted regression (LWR).

        ``tau = ts[-1] - ts[0]``, ``y0 = ys[0]``, ``goal = ys[-1]``. The target forcing term
        ``f_target = (tau^2 ydd + D tau yd - K (y_g - y)) / v`` is regressed on the phase x with
        one weighted least-squares line ``a_i x + b_i`` per kernel, weighted by the kernel's
        normalised activation phi_i, as DmpBbo's LWR does (C++ and Python). Kernels: see
        :func:`default_kernels` on the data's phase range [0, 1].

        Args:
            ts: sample times [s], strictly increasing, shape (n_ticks,), n_ticks >= 3.
            ys: positions, shape (n_ticks, n_dims).
            n_basis: number of kernels per dimension.
            yds: velocities, shape (n_ticks, n_dims); default: ``np.gradient`` of ys.
            ydds: accelerations, shape (n_ticks, n_dims); default: ``np.gradient`` of yds.

        Returns:
            The fitted DMP.
        """
        ts = times("ts", ts, min_len=3)
        ys = to_float("ys", ys)
        if ys.ndim != 2 or ys.shape[0] != ts.size or ys.shape[1] == 0:
            raise ValueError(
                f"ys has shape {fmt_shape(ys.shape)}, expected (n_ticks, n_dims) = ({ts.size}, "
                "n_dims) with n_dims >= 1"
            )
        shape = ys.shape
        what = f"(n_ticks, n_dims) = {fmt_shape(shape)}"
        ys = as_float_array("ys", ys, shape, what)
        n_basis = check_n_basis(n_basis)
        t = ts - ts[0]
        if yds is None:
            yds = np.gradient(ys, t, axis=0, edge_order=2)
        else:
            yds = as_float_array("yds", yds, shape, what)
        if ydds is None:
            ydds = np.gradient(yds, t, axis=0, edge_order=2)
        else:
            ydds = as_float_array("ydds", ydds, shape, what)

        centres, sigma2 = default_kernels(n_basis)
        n_dims = shape[1]
        zeros = np.zeros((n_dims, n_basis))
        dmp = cls(t[-1], ys[0], ys[-1], zeros, zeros, zeros + centres, zeros + sigma2)
        tau = dmp.tau
        xs = dmp.phase(t)
        f_target = (
            tau**2 * ydds + DAMPING * tau * yds - STIFFNESS * (dmp.delayed_goal(t) - ys)
        ) / dmp.gating(t)[:, None]

        # One weighted least-squares line per kernel, all kernels and dimensions at once.
        phi = normalised_kernels(xs, centres, sigma2).T  # (n_ticks, n_basis)
        design = np.stack([xs, np.ones_like(xs)], axis=1)  # (n_ticks, 2)
        normal = np.einsum("tk,ti,tj->kij", phi, design, design)  # (n_basis, 2, 2)
        rhs = np.einsum("tk,ti,td->kid", phi, design, f_target)  # (n_basis, 2, n_dims)
        lines = np.linalg.solve(normal, rhs)  # (n_basis, 2, n_dims)
        return dataclasses.replace(dmp, a=lines[:, 0, :].T, b=lines[:, 1, :].T)

    # ------------------------------------------------------------------ shape
    @property
    def n_dims(self) -> int:
        """Number of output dimensions."""
        return int(self.y0.size)

    @property
    def n_basis(self) -> int:
        """Number of kernels per output dimension."""
        return int(self.a.shape[1])

    # ------------------------------------------------------------------ parameters
    def n_params(self, groups: str | Sequence[str] = PARAM_GROUPS) -> int:
        """Length of the parameter vector restricted to ``groups``."""
        return self.n_dims * len(check_groups(groups, PARAM_GROUPS)) * self.n_basis

    @property
    def params(self) -> FloatArray:
        """All forcing-term parameters, parameter order, shape (n_dims * 4 * n_basis,) (a copy)."""
        return self.get_params()

    def get_params(self, groups: str | Sequence[str] = PARAM_GROUPS) -> FloatArray:
        """Flat parameter vector of the chosen groups.

        Args:
            groups: names among ``PARAM_GROUPS``, unique and in the same order.

        Returns:
            For each dimension, the chosen groups in the parameter order, each n_basis values;
            shape (n_dims * len(groups) * n_basis,).
        """
        sel = check_groups(groups, PARAM_GROUPS)
        return np.stack([getattr(self, g) for g in sel], axis=1).ravel()

    def with_params(self, theta: ArrayLike, groups: str | Sequence[str] = PARAM_GROUPS) -> DMP:
        """A new DMP whose chosen groups are taken from ``theta`` (layout of :meth:`get_params`).

        Raises:
            ValueError: on a wrong shape, a non-finite value, a width sigma2 <= 0 or an unknown
                group name.
        """
        sel = check_groups(groups, PARAM_GROUPS)
        n = self.n_dims * len(sel) * self.n_basis
        arr = to_float("theta", theta)
        if arr.shape != (n,):
            raise ValueError(
                f"theta has shape {fmt_shape(arr.shape)}, expected ({n},) = {self.n_dims} dims "
                f"x {len(sel)} groups x {self.n_basis} basis"
            )
        if not np.isfinite(arr).all():
            idx = np.flatnonzero(~np.isfinite(arr))[:5].tolist()
            raise ValueError(f"theta must be finite, got non-finite values at indices {idx}")
        blocks = arr.reshape(self.n_dims, len(sel), self.n_basis)
        return dataclasses.replace(self, **{g: blocks[:, k, :] for k, g in enumerate(sel)})

    def param_group_labels(self, groups: str | Sequence[str] = PARAM_GROUPS) -> NDArray[np.str_]:
        """Group name of every entry of :meth:`get_params` (e.g. for per-group scaling).

        Returns:
            Array of strings, shape (n_dims * len(groups) * n_basis,).
        """
        sel = check_groups(groups, PARAM_GROUPS)
        return np.tile(np.repeat(np.array(sel), self.n_basis), self.n_dims)

    # ------------------------------------------------------------------ subsystems
    def phase(self, ts: ArrayLike) -> FloatArray:
        """Phase x(t) = min(t / tau, 1) at times ``ts`` [s] (t >= 0), same shape as ts."""
        return np.minimum(np.asarray(ts, dtype=float) / self.tau, 1.0)

    def gating(self, ts: ArrayLike) -> FloatArray:
        """Logistic gating v(t), 1 at t = 0, 0.1 at t = tau, decaying to 0; same shape as ts."""
        # v = v_max / (1 + (v_max - 1) exp(-r t)); written with logaddexp so that it never
        # overflows for t >> tau.
        expo = -_R_TAU * np.asarray(ts, dtype=float) / self.tau
        return _V_MAX * np.exp(-np.logaddexp(0.0, math.log(GATING_D) + expo))

    def delayed_goal(self, ts: ArrayLike) -> FloatArray:
        """Delayed goal y_g(t) at times ``ts`` [s], shape (n_ticks, n_dims)."""
        decay = np.exp(-ALPHA_GOAL * np.asarray(ts, dtype=float) / self.tau)
        return self.goal + np.multiply.outer(decay, self.y0 - self.goal)

    def forcing_function(self, xs: ArrayLike) -> FloatArray:
        """Ungated forcing term f(x) at phases ``xs``, shape (n_ticks, n_dims).

        Args:
            xs: phases, shape (n_ticks,).
        """
        xs = np.asarray(xs, dtype=float).reshape(-1)
        phi = normalised_kernels(xs, self.c, self.sigma2)  # (n_dims, n_basis, n)
        lines = self.a[..., None] * xs + self.b[..., None]  # (n_dims, n_basis, n)
        return np.einsum("dkn,dkn->nd", phi, lines)

    # ------------------------------------------------------------------ integration
    def rollout(self, ts: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Integrate the DMP and sample it at times ``ts``.

        Args:
            ts: times since the start of the movement [s], strictly increasing, >= 0, shape
                (n_ticks,); may extend past tau (the DMP then converges to the goal).

        Returns:
            positions, velocities [/s], accelerations [/s^2], each shape (n_ticks, n_dims).
            Accelerations are the ODE's right-hand side at the sampled state, not differences.
        """
        ts = times("ts", ts)
        if ts[0] < 0.0:
            raise ValueError(f"ts must be >= 0 (time since the DMP's start) [s], got {ts[0]!r}")
        tau = self.tau
        stiff, damp = STIFFNESS / tau**2, DAMPING / tau  # y'' = u - stiff y - damp y'

        # Internal uniform grid: the output step itself (subdivided) when ts is uniform and on
        # a multiple of its step, otherwise the coarsest allowed step plus a partial step.
        h_max = tau / _STEPS_PER_TAU
        h = h_max
        if ts.size > 1:
            dt = (ts[-1] - ts[0]) / (ts.size - 1)
            k0 = ts[0] / dt
            uniform = np.abs(np.diff(ts) - dt).max() <= 1e-9 * dt
            if uniform and abs(k0 - round(k0)) <= 1e-6:
                h = dt / math.ceil(dt / h_max - 1e-9)
        idx = np.floor(ts / h + _GRID_SNAP).astype(np.int64)
        delta = np.maximum(ts - idx * h, 0.0)
        partial = delta > _GRID_SNAP * h

        t_grid = np.arange(idx[-1] + 1) * h
        u_grid = self._drive(t_grid)  # (n_grid, n_dims)

        # Exact discretisation with first-order hold: s[k+1] = Phi s[k] + b0 u[k] + b1 u[k+1].
        phi, b0, b1 = self._foh(np.array([h]))
        phi, b0, b1 = phi[0], b0[0], b1[0]
        # As a filter: s[k] = Phi^k (s0 - b1 u0) + sum_j g[k-j] u[j], G(z) = (zI-Phi)^-1 (z b1 + b0)
        den = np.array([1.0, -np.trace(phi), np.linalg.det(phi)])
        num_y = np.array(
            [b1[0], b0[0] - phi[1, 1] * b1[0] + phi[0, 1] * b1[1],
             -phi[1, 1] * b0[0] + phi[0, 1] * b0[1]]
        )  # fmt: skip
        num_yd = np.array(
            [b1[1], phi[1, 0] * b1[0] + b0[1] - phi[0, 0] * b1[1],
             phi[1, 0] * b0[0] - phi[0, 0] * b0[1]]
        )  # fmt: skip
        forced_y = scipy.signal.lfilter(num_y, den, u_grid, axis=0)[idx]
        forced_yd = scipy.signal.lfilter(num_yd, den, u_grid, axis=0)[idx]
        # Phi^k = expm(A t_k), closed form for the critically damped double eigenvalue lam.
        lam = -0.5 * damp
        tk = t_grid[idx][:, None]
        ek = np.exp(lam * tk)
        cy = self.y0 - b1[0] * u_grid[0]
        cyd = -b1[1] * u_grid[0]
        y = ek * ((1.0 - lam * tk) * cy + tk * cyd) + forced_y
        yd = ek * (-(lam**2) * tk * cy + (1.0 + lam * tk) * cyd) + forced_yd

        u_out = u_grid[idx]
        if partial.any():
            # Exact propagation from the grid point to the sample time, same first-order hold.
            p_phi, p_b0, p_b1 = self._foh(delta[partial])
            u_k = u_out[partial]
            u_t = u_out[partial] = self._drive(ts[partial])
            y_k, yd_k = y[partial], yd[partial]
            y[partial] = (
                p_phi[:, 0, 0, None] * y_k + p_phi[:, 0, 1, None] * yd_k
                + p_b0[:, 0, None] * u_k + p_b1[:, 0, None] * u_t
            )  # fmt: skip
            yd[partial] = (
                p_phi[:, 1, 0, None] * y_k + p_phi[:, 1, 1, None] * yd_k
                + p_b0[:, 1, None] * u_k + p_b1[:, 1, None] * u_t
            )  # fmt: skip
        ydd = u_out - stiff * y - damp * yd
        return y, yd, ydd

    def _drive(self, ts: FloatArray) -> FloatArray:
        """Input u(t) = (K y_g + v f(x)) / tau^2 of the spring-damper, shape (n, n_dims)."""
        gated = self.gating(ts)[:, None] * self.forcing_function(self.phase(ts))
        return (STIFFNESS * self.delayed_goal(ts) + gated) / self.tau**2

    def _foh(self, steps: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """First-order-hold discretisation of (y, yd)' = A (y, yd) + B u over each step [s].

        Closed form for the critically damped A (double eigenvalue lam = -D / (2 tau)):
        ``expm(A s) = exp(lam s) [[1 - lam s, s], [-lam^2 s, 1 + lam s]]``; the input integrals
        reduce to ``J_n(mu) = int_0^1 s^n exp(mu s) ds`` with ``mu = lam step``, summed as power
        series (steps never exceed tau / _STEPS_PER_TAU, so |mu| <= 0.005 and 12 terms are exact
        to round-off).

        Args:
            steps: step lengths [s], shape (n,), 0 < step <= tau / _STEPS_PER_TAU.

        Returns:
            phi (n, 2, 2), b0 (n, 2), b1 (n, 2) such that
            ``s(t + step) = phi s(t) + b0 u(t) + b1 u(t + step)`` for u linear over the step.
        """
        lam = -0.5 * DAMPING / self.tau
        mu = lam * steps
        if np.abs(mu).max() > 0.5:
            raise RuntimeError(f"integration step too long for the series: {steps.max()!r} s")
        k = np.arange(_SERIES_TERMS)
        terms = np.cumprod(
            np.concatenate([np.ones((mu.size, 1)), mu[:, None] / k[1:]], axis=1), axis=1
        )
        j0, j1, j2 = ((terms / (k + n + 1)).sum(axis=1) for n in range(3))
        em = np.exp(mu)
        phi = np.empty((mu.size, 2, 2))
        phi[:, 0, 0] = em * (1.0 - mu)
        phi[:, 0, 1] = em * steps
        phi[:, 1, 0] = -em * lam**2 * steps
        phi[:, 1, 1] = em * (1.0 + mu)
        g0 = np.stack([steps**2 * j1, steps * (j0 + mu * j1)], axis=1)
        b1 = np.stack([steps**2 * (j1 - j2), steps * (j0 - j1 + mu * (j1 - j2))], axis=1)
        return phi, g0 - b1, b1
