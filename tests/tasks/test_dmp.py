"""Tests of mtof_gym.tasks.dmp: the Kulvicius-2012 joining DMP, its exact rollout, its LWR fit."""

from __future__ import annotations

import ast
import dataclasses
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from mtof_gym.tasks.dmp import ALPHA_GOAL, DAMPING, DMP, GATING_D, PARAM_GROUPS, STIFFNESS
from mtof_gym.tasks.kernels import default_kernels
from mtof_gym.tasks.minimum_jerk import minimum_jerk

Y0 = np.array([0.2, 0.1, 0.6])
GOAL = np.array([0.45, 0.0, 0.8])
DURATION = 4.0  # [s]
DT = 1e-3  # [s]


def demo(y0=Y0, goal=GOAL, duration=DURATION, dt=DT):
    ts = np.arange(round(duration / dt) + 1) * dt
    return (ts, *minimum_jerk(y0, goal, duration, ts))


@pytest.fixture(scope="module")
def fitted() -> DMP:
    ts, ys, _, _ = demo()
    return DMP.fit(ts, ys, n_basis=5)


def perturbed(dmp: DMP, rng: np.random.Generator, scale: float = 1.0) -> DMP:
    """Fitted params plus Gaussian noise the size of each param; widths kept positive."""
    theta = dmp.params
    theta = theta + scale * rng.normal(size=theta.size) * np.abs(theta)
    widths = dmp.param_group_labels() == "sigma2"
    theta[widths] = np.maximum(np.abs(theta[widths]), 1e-4)
    return dmp.with_params(theta)


def relative_rms(ys: np.ndarray, ref: np.ndarray, amplitude: np.ndarray) -> float:
    """Largest over dimensions of the RMS error relative to that dimension's amplitude."""
    return float((np.sqrt(np.mean((ys - ref) ** 2, axis=0)) / np.abs(amplitude)).max())


def reference_rollout(dmp: DMP, ts: np.ndarray) -> np.ndarray:
    """The DMP as the full 5-subsystem ODE (no closed forms), integrated by DOP853."""
    tau, nd = dmp.tau, dmp.n_dims
    r = -np.log(((1 + GATING_D) / 0.1 - 1) / GATING_D) / tau

    def rhs(_t, s):
        y, z, yg = s[:nd], s[nd : 2 * nd], s[2 * nd : 3 * nd]
        x, v = s[3 * nd], s[3 * nd + 1]
        f = dmp.forcing_function(np.array([min(x, 1.0)]))[0]
        return np.concatenate(
            [
                z / tau,
                (STIFFNESS * (yg - y) - DAMPING * z + v * f) / tau,
                ALPHA_GOAL * (dmp.goal - yg) / tau,
                [1.0 / tau, r * v * (1.0 - v / (1.0 + GATING_D))],
            ]
        )

    s0 = np.concatenate([dmp.y0, np.zeros(nd), dmp.y0, [0.0, 1.0]])
    sol = solve_ivp(
        rhs, (0.0, ts[-1]), s0, t_eval=ts, method="DOP853", rtol=1e-11, atol=1e-13, max_step=0.05
    )
    assert sol.success
    return sol.y[:nd].T


# ---------------------------------------------------------------------------- subsystems
def test_subsystems_closed_forms():
    dmp = DMP.unforced(2.0, Y0, GOAL)
    ts = np.array([0.0, 1.0, 2.0, 3.0, 6.0, 1e4])
    np.testing.assert_allclose(dmp.phase(ts), [0.0, 0.5, 1.0, 1.0, 1.0, 1.0])
    v = dmp.gating(ts)
    assert v[0] == pytest.approx(1.0, abs=1e-12)
    assert v[2] == pytest.approx(0.1, rel=1e-12)
    assert np.all(np.diff(v) < 0) and v[-1] == 0.0 and np.isfinite(v).all()
    yg = dmp.delayed_goal(ts)
    np.testing.assert_allclose(yg[0], Y0)
    np.testing.assert_allclose(yg[-1], GOAL)


def test_gating_and_goal_solve_their_odes():
    dmp = DMP.unforced(2.0, Y0, GOAL)
    ts = np.linspace(0.0, 4.0, 40001)
    v, yg = dmp.gating(ts), dmp.delayed_goal(ts)
    r = -np.log(((1 + GATING_D) / 0.1 - 1) / GATING_D) / dmp.tau
    np.testing.assert_allclose(
        np.gradient(v, ts)[1:-1], (r * v * (1 - v / (1 + GATING_D)))[1:-1], atol=1e-5
    )
    np.testing.assert_allclose(
        np.gradient(yg, ts, axis=0)[1:-1], (ALPHA_GOAL * (GOAL - yg) / dmp.tau)[1:-1], atol=1e-5
    )


def test_forcing_function_normalised_and_finite():
    dmp = DMP.unforced(1.0, [0.0, 0.0], [1.0, 1.0], n_basis=4)
    dmp = dataclasses.replace(dmp, b=np.full((2, 4), 3.0))
    xs = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(dmp.forcing_function(xs), 3.0)  # weights sum to 1
    # Very narrow kernels far from x: every psi underflows, phi must stay finite.
    narrow = dataclasses.replace(
        dmp, c=np.full((2, 4), 0.2), sigma2=np.full((2, 4), 1e-8), b=np.arange(8.0).reshape(2, 4)
    )
    f = narrow.forcing_function(np.array([0.9]))
    assert np.isfinite(f).all()
    np.testing.assert_allclose(f, [[1.5, 5.5]])  # equal kernels: their mean


def test_default_kernels_intersect_at_half():
    c, s2 = default_kernels(5)
    np.testing.assert_allclose(c, [0.0, 0.25, 0.5, 0.75, 1.0])
    mid = 0.5 * (c[0] + c[1])
    assert np.exp(-((mid - c[0]) ** 2) / (2 * s2[0])) == pytest.approx(0.5)
    np.testing.assert_allclose(s2, 0.25**2 / (8 * np.log(2)))


# ---------------------------------------------------------------------------- rollout
def test_zero_forcing_is_critically_damped_move_to_goal():
    tau = 2.0
    dmp = DMP.unforced(tau, Y0, GOAL)
    ts = np.arange(round(3 * tau / DT) + 1) * DT
    y, yd, ydd = dmp.rollout(ts)
    amp = GOAL - Y0
    np.testing.assert_allclose(y[0], Y0)
    np.testing.assert_allclose(yd[0], 0.0, atol=1e-15)
    # Monotone per dimension, never past the goal.
    steps = np.diff(y, axis=0) * np.sign(amp)
    assert steps.min() >= -1e-12
    progress = (y - Y0) / amp
    assert progress.max() <= 1.0 + 1e-12
    np.testing.assert_allclose(y[-1], GOAL, atol=1e-6 * np.abs(amp).max())
    # Smooth: acceleration bounded and continuous (no jump larger than a few tick's worth).
    assert np.abs(np.diff(ydd, axis=0)).max() < 0.05 * np.abs(ydd).max()


def test_rollout_matches_reference_ode(fitted):
    rng = np.random.default_rng(1)
    for dmp in (fitted, perturbed(fitted, rng)):
        ts = np.arange(0.0, 3 * dmp.tau, 0.01)
        ref = reference_rollout(dmp, ts)
        span = np.ptp(ref, axis=0)
        np.testing.assert_array_less(np.abs(dmp.rollout(ts)[0] - ref).max(axis=0), 1e-5 * span)
        # Arbitrary, non-uniform sample times take the exact partial-step path.
        tn = np.sort(rng.uniform(0.0, 3 * dmp.tau, 200))
        err = np.abs(dmp.rollout(tn)[0] - reference_rollout(dmp, tn)).max(axis=0)
        np.testing.assert_array_less(err, 1e-5 * span)


@pytest.mark.parametrize("dt", [2e-3, 2e-2])
def test_refining_time_step_10x_changes_rollout_little(fitted, dt):
    rng = np.random.default_rng(2)
    for dmp in (fitted, perturbed(fitted, rng), perturbed(fitted, rng, scale=3.0)):
        n = round(3 * dmp.tau / dt)
        coarse = dmp.rollout(np.arange(n + 1) * dt)[0]
        fine = dmp.rollout(np.arange(10 * n + 1) * (dt / 10))[0][::10]
        span = np.ptp(fine, axis=0)
        np.testing.assert_array_less(np.abs(coarse - fine).max(axis=0), 1e-4 * span)


def test_rollout_sample_times_not_on_a_grid(fitted):
    ts = np.arange(0.0, 6.0, 1e-3)
    y, yd, ydd = fitted.rollout(ts)
    # The same instants, sampled with an offset start (partial steps from a coarser grid): they
    # agree to the discretisation error (1e-7 of the peak for positions, a few 1e-6 for the
    # derivatives).
    sub = slice(1234, 5678, 7)
    for y2, ref in zip(fitted.rollout(ts[sub]), (y[sub], yd[sub], ydd[sub]), strict=True):
        np.testing.assert_allclose(y2, ref, rtol=0, atol=1e-5 * np.abs(ref).max())
    single = fitted.rollout([2.5])[0]
    np.testing.assert_allclose(single[0], y[2500], rtol=0, atol=1e-7)


def test_closed_form_discretisation_matches_expm(fitted):
    tau = fitted.tau
    steps = np.array([1e-12, 1e-6, 1e-4, tau / 2000])
    phi, b0, b1 = fitted._foh(steps)
    # Augmented state (y, yd, u, u'): its matrix exponential holds the first-order-hold terms.
    m = np.zeros((4, 4))
    m[0, 1], m[1, 0], m[1, 1], m[1, 2], m[2, 3] = 1.0, -STIFFNESS / tau**2, -DAMPING / tau, 1, 1
    for k, h in enumerate(steps):
        e = scipy.linalg.expm(m * h)
        g1 = e[:2, 3] / h
        np.testing.assert_allclose(phi[k], e[:2, :2], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(b1[k], g1, rtol=1e-12, atol=1e-30)
        np.testing.assert_allclose(b0[k], e[:2, 2] - g1, rtol=1e-12, atol=1e-30)


def test_velocity_and_acceleration_consistent_with_positions(fitted):
    rng = np.random.default_rng(3)
    dmp = perturbed(fitted, rng)
    ts = np.arange(0.0, 2 * dmp.tau, 1e-3)
    y, yd, ydd = dmp.rollout(ts)
    fd_v = np.gradient(y, ts, axis=0)[1:-1]
    fd_a = np.gradient(yd, ts, axis=0)[1:-1]
    np.testing.assert_allclose(fd_v, yd[1:-1], atol=1e-4 * np.abs(yd).max())
    np.testing.assert_allclose(fd_a, ydd[1:-1], atol=1e-3 * np.abs(ydd).max())
    # The acceleration is the ODE's right-hand side.
    u = (STIFFNESS * dmp.delayed_goal(ts) + dmp.gating(ts)[:, None] * dmp.forcing_function(
        dmp.phase(ts)
    )) / dmp.tau**2  # fmt: skip
    np.testing.assert_allclose(
        ydd, u - STIFFNESS / dmp.tau**2 * y - DAMPING / dmp.tau * yd, atol=1e-10
    )


def test_random_parameters_converge_to_goal(fitted):
    rng = np.random.default_rng(4)
    amp = np.abs(GOAL - Y0).max()
    for _ in range(20):
        dmp = perturbed(fitted, rng, scale=2.0)
        # Centres anywhere, not only in the phase range.
        dmp = dataclasses.replace(dmp, c=dmp.c + rng.normal(size=dmp.c.shape))
        y = dmp.rollout(np.array([0.0, 3 * dmp.tau]))[0]
        assert np.isfinite(y).all()
        assert np.abs(y[-1] - GOAL).max() <= 1e-3 * amp


# ---------------------------------------------------------------------------- fitting
def test_fit_reproduces_3d_minimum_jerk_reach_5_kernels():
    ts, ys, _, _ = demo()
    dmp = DMP.fit(ts, ys, n_basis=5)
    np.testing.assert_allclose(dmp.y0, Y0)
    np.testing.assert_allclose(dmp.goal, GOAL)
    assert dmp.tau == pytest.approx(DURATION)
    err = relative_rms(dmp.rollout(ts)[0], ys, GOAL - Y0)
    # DmpBbo quotes 1.24% for the same scheme and kernels. This fit, integrated exactly, gives
    # 1.2403%; the same fit integrated with DmpBbo's explicit Euler scheme at 1 ms gives 1.2370%
    # (its integration error happens to cancel part of the fit error). So the bar is DmpBbo's
    # figure at the precision it is quoted with, not below it.
    assert err < 0.01245, f"relative RMS error {100 * err:.4f}%"


def test_fit_reproduces_1d_minimum_jerk_reach_8_kernels():
    ts, ys, _, _ = demo(y0=[0.1], goal=[0.5], duration=3.0)
    dmp = DMP.fit(ts, ys, n_basis=8)
    err = relative_rms(dmp.rollout(ts)[0], ys, np.array([0.4]))
    # DmpBbo quotes 0.34%; exact rollout 0.3405%, Euler at 1 ms 0.3362% (see above).
    assert err < 0.00345, f"relative RMS error {100 * err:.4f}%"


def test_fit_with_analytic_derivatives_and_time_offset():
    ts, ys, yds, ydds = demo()
    numeric = DMP.fit(ts, ys)
    analytic = DMP.fit(ts + 10.0, ys, yds=yds, ydds=ydds)
    assert analytic.tau == pytest.approx(DURATION)
    np.testing.assert_allclose(analytic.params, numeric.params, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(analytic.rollout(ts)[0], numeric.rollout(ts)[0], atol=1e-6)


def test_fit_single_kernel_and_more_dims():
    ts, ys, _, _ = demo(y0=np.zeros(5), goal=np.arange(1.0, 6.0), duration=1.0)
    dmp = DMP.fit(ts, ys, n_basis=1)
    assert (dmp.n_dims, dmp.n_basis) == (5, 1)
    y = dmp.rollout(np.array([0.0, 3.0]))[0]
    np.testing.assert_allclose(y[-1], dmp.goal, atol=1e-6)


# ---------------------------------------------------------------------------- parameters
def test_params_round_trip(fitted):
    theta = fitted.params
    assert theta.shape == (3 * 4 * 5,) == (fitted.n_params(),)
    again = fitted.with_params(theta)
    assert again is not fitted
    np.testing.assert_array_equal(again.params, theta)
    # The parameter order: per dimension, [a, b, c, sigma2], n_basis each.
    blocks = theta.reshape(3, 4, 5)
    for k, g in enumerate(PARAM_GROUPS):
        np.testing.assert_array_equal(blocks[:, k, :], getattr(fitted, g))
    labels = fitted.param_group_labels()
    assert list(labels[:20]) == ["a"] * 5 + ["b"] * 5 + ["c"] * 5 + ["sigma2"] * 5
    assert list(labels[20:40]) == list(labels[:20])


@pytest.mark.parametrize("groups", [("a", "b"), ("c", "sigma2"), ("b",), "sigma2", PARAM_GROUPS])
def test_params_group_subsets(fitted, groups):
    sel = (groups,) if isinstance(groups, str) else groups
    sub = fitted.get_params(groups)
    assert sub.shape == (fitted.n_dims * len(sel) * fitted.n_basis,) == (fitted.n_params(groups),)
    np.testing.assert_array_equal(fitted.with_params(sub, groups).params, fitted.params)
    changed = fitted.with_params(sub * 1.5, groups)
    np.testing.assert_array_equal(changed.get_params(groups), sub * 1.5)
    assert list(fitted.param_group_labels(groups)[: len(sel) * 5]) == [
        g for g in sel for _ in range(5)
    ]
    for g in PARAM_GROUPS:
        if g not in sel:
            np.testing.assert_array_equal(getattr(changed, g), getattr(fitted, g))


def test_dmp_is_immutable(fitted):
    before = fitted.params
    with pytest.raises(ValueError, match="read-only"):
        fitted.a[0, 0] = 1.0
    with pytest.raises(AttributeError):
        fitted.tau = 1.0  # type: ignore[misc]
    got = fitted.params
    got[:] = 0.0
    fitted.with_params(np.ones_like(before))
    np.testing.assert_array_equal(fitted.params, before)


# ---------------------------------------------------------------------------- validation
def test_with_params_shape_message(fitted):
    msg = "theta has shape (7,), expected (60,) = 3 dims x 4 groups x 5 basis"
    with pytest.raises(ValueError, match=re.escape(msg)):
        fitted.with_params(np.zeros(7))
    msg = "theta has shape (2, 15), expected (30,) = 3 dims x 2 groups x 5 basis"
    with pytest.raises(ValueError, match=re.escape(msg)):
        fitted.with_params(np.zeros((2, 15)), groups=("a", "b"))


def test_with_params_rejects_non_finite_and_bad_widths(fitted):
    theta = fitted.params
    theta[3] = np.nan
    with pytest.raises(ValueError, match=re.escape("theta must be finite, got non-finite")):
        fitted.with_params(theta)
    sub = fitted.get_params("sigma2")
    sub[5 + 2] = -0.1  # dim 1, basis 2
    msg = "sigma2 (kernel widths) must be > 0, got -0.1 at dim 1, basis 2"
    with pytest.raises(ValueError, match=re.escape(msg)):
        fitted.with_params(sub, groups="sigma2")
    sub[5 + 2] = 0.0
    with pytest.raises(ValueError, match=re.escape("must be > 0, got 0.0")):
        fitted.with_params(sub, groups="sigma2")


def test_unknown_or_misordered_groups(fitted):
    msg = "unknown parameter group(s) ['w'], valid groups are ['a', 'b', 'c', 'sigma2']"
    with pytest.raises(ValueError, match=re.escape(msg)):
        fitted.get_params(("a", "w"))
    order = "listed in the order ['a', 'b', 'c', 'sigma2'] (slopes, offsets, centres, widths)"
    with pytest.raises(ValueError, match=re.escape(order) + r", got \['b', 'a'\]"):
        fitted.get_params(("b", "a"))
    with pytest.raises(ValueError, match=re.escape(order)):
        fitted.with_params(np.zeros(30), groups=("a", "a"))
    with pytest.raises(ValueError, match="at least one"):
        fitted.get_params(())


@pytest.mark.parametrize("tau", [0.0, -1.0, np.inf, np.nan, "x"])
def test_bad_duration(tau):
    with pytest.raises(ValueError, match=r"tau must be a finite duration > 0 \[s\], got"):
        DMP.unforced(tau, Y0, GOAL)
    with pytest.raises(ValueError, match=r"duration must be a finite duration > 0 \[s\]"):
        minimum_jerk(Y0, GOAL, tau, np.zeros(3))


def test_constructor_shape_messages():
    base = DMP.unforced(1.0, Y0, GOAL)
    with pytest.raises(ValueError, match=re.escape("goal has shape (2,), expected (3,)")):
        DMP.unforced(1.0, Y0, GOAL[:2])
    with pytest.raises(ValueError, match=re.escape("b has shape (3, 4), expected (3, 5)")):
        dataclasses.replace(base, b=np.zeros((3, 4)))
    with pytest.raises(ValueError, match=re.escape("a has shape (2, 5), expected (n_dims, n_")):
        dataclasses.replace(base, a=np.zeros((2, 5)))
    with pytest.raises(ValueError, match=re.escape("c must be finite, got non-finite values")):
        dataclasses.replace(base, c=np.full((3, 5), np.inf))
    with pytest.raises(ValueError, match=re.escape("y0 has shape (), expected (n_dims,)")):
        dataclasses.replace(base, y0=np.float64(1.0))
    with pytest.raises(ValueError, match="n_basis must be an integer >= 1, got 0"):
        DMP.unforced(1.0, Y0, GOAL, n_basis=0)


def test_fit_and_rollout_input_messages(fitted):
    ts, ys, _, _ = demo()
    with pytest.raises(ValueError, match=re.escape("ys has shape (4001,), expected (n_ticks,")):
        DMP.fit(ts, ys[:, 0])
    with pytest.raises(ValueError, match=re.escape("ys has shape (4000, 3), expected (n_ticks")):
        DMP.fit(ts, ys[:-1])
    bad = ys.copy()
    bad[10, 1] = np.nan
    with pytest.raises(ValueError, match=re.escape("ys must be finite, got non-finite values")):
        DMP.fit(ts, bad)
    with pytest.raises(
        ValueError,
        match=re.escape("ts must be strictly increasing, got ts[0] = 0.0 followed by 0.0"),
    ):
        DMP.fit(np.r_[0.0, 0.0, ts[2:]], ys)
    with pytest.raises(ValueError, match=re.escape("ydds has shape (3, 3), expected (4001, 3)")):
        DMP.fit(ts, ys, ydds=np.zeros((3, 3)))
    with pytest.raises(ValueError, match=re.escape("ts must be >= 0")):
        fitted.rollout([-0.1, 0.0])
    with pytest.raises(ValueError, match=re.escape("ts has shape (2, 2), expected (n_ticks,)")):
        fitted.rollout(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="ts must be finite"):
        fitted.rollout([0.0, np.nan])
    with pytest.raises(ValueError, match="strictly increasing"):
        fitted.rollout([0.0, 1.0, 1.0])


# ---------------------------------------------------------------------------- helpers
def test_minimum_jerk_profile():
    ts = np.linspace(-0.5, 3.5, 40001)
    y, yd, ydd = minimum_jerk(Y0, GOAL, 3.0, ts)
    assert y.shape == yd.shape == ydd.shape == (ts.size, 3)
    np.testing.assert_allclose(y[0], Y0)
    np.testing.assert_allclose(y[-1], GOAL)
    mid = np.searchsorted(ts, 1.5)
    np.testing.assert_allclose(y[mid], 0.5 * (Y0 + GOAL), atol=1e-6)
    np.testing.assert_allclose(yd[mid], 1.875 * (GOAL - Y0) / 3.0, rtol=1e-6)
    np.testing.assert_allclose(np.gradient(y, ts, axis=0), yd, atol=1e-6)
    np.testing.assert_allclose(np.gradient(yd, ts, axis=0), ydd, atol=1e-4)
    scalar = minimum_jerk(0.0, 1.0, 1.0, np.array([0.5]))[0]
    assert scalar.shape == (1, 1) and scalar[0, 0] == pytest.approx(0.5)


@pytest.mark.parametrize("name", ["dmp", "arrays", "kernels", "minimum_jerk"])
def test_module_imports_only_numpy_scipy_and_stdlib(name):
    """The DMP code stands alone: numpy, scipy, the stdlib and its own modules."""
    import importlib

    mod = importlib.import_module(f"mtof_gym.tasks.{name}")
    tree = ast.parse(Path(mod.__file__).read_text())
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            own = node.module in {f"mtof_gym.tasks.{m}" for m in ("arrays", "kernels")}
            roots.add("own" if own or node.module == "mtof_gym.tasks.minimum_jerk" else
                      node.module.split(".")[0])  # fmt: skip
    assert roots - set(sys.stdlib_module_names) <= {"numpy", "scipy", "own"}
    assert set(mod.__all__) <= set(dir(mod))
