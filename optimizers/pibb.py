"""PI^BB: reward-weighted averaging with a decaying or adapted Gaussian (paper eq. 8, 9).

The update rules are pure functions (:func:`pibb_weights`, :func:`pibb_update`), usable without the
:class:`PIBB` class, in the manner of DmpBbo's ``updaters.py``.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optimizers.base import Optimizer, RepairedMode, Seed
from optimizers.errors import OptimizerError
from optimizers.registration import register
from optimizers.validation import as_vector, is_number, positive_vector

__all__ = ["COVARIANCE_UPDATES", "PIBB", "floor_covariance", "pibb_update", "pibb_weights"]

COVARIANCE_UPDATES = ("decay", "adapt")
"""Valid values of the ``covariance`` option."""

CovarianceUpdate = Literal["decay", "adapt"]


def pibb_weights(costs: ArrayLike, eliteness: float = 10.0) -> NDArray[np.float64]:
    """Turn costs into PI^BB weights (eq. 8).

    ``p_k = exp(-h (J_k - min J) / (max J - min J))``, normalised to sum to 1; uniform when all
    costs are equal. Invariant to adding a constant to the costs and to scaling them by a positive
    factor (up to rounding).

    Args:
        costs: one finite cost per sample, lower is better  # (n,)
        eliteness: h > 0; larger gives more weight to the best samples.

    Returns:
        weights, non-negative and summing to 1  # (n,)
    """
    costs_arr = np.asarray(costs, dtype=float)
    if costs_arr.ndim != 1 or costs_arr.size == 0:
        raise OptimizerError(
            f"costs must be a non-empty 1-D array (n,), got shape {costs_arr.shape}"
        )
    if not np.all(np.isfinite(costs_arr)):
        raise OptimizerError(f"costs must be finite, got {costs_arr.tolist()}")
    if not (np.isfinite(eliteness) and eliteness > 0):
        raise OptimizerError(f"eliteness must be finite and > 0, got {eliteness!r}")
    lowest = costs_arr.min()
    spread = costs_arr.max() - lowest
    if spread == 0:
        return np.full(costs_arr.size, 1.0 / costs_arr.size)
    weights = np.exp(-eliteness * (costs_arr - lowest) / spread)
    return weights / weights.sum()


def floor_covariance(cov: ArrayLike, min_sigma: ArrayLike) -> NDArray[np.float64]:
    """Raise a covariance just enough that ``cov - diag(min_sigma)**2`` is positive semi-definite.

    Then every marginal standard deviation is at least ``min_sigma`` and the matrix is positive
    definite (sampleable), even if ``cov`` was rank-deficient (a reward-weighted covariance of
    fewer samples than parameters). A diagonal ``cov`` is floored entry by entry; a full one by
    clipping the eigenvalues of ``D^-1 cov D^-1`` at 1, with ``D = diag(min_sigma)``.
    A matrix that already satisfies the floor is returned unchanged (as a copy).

    Args:
        cov: symmetric positive semi-definite matrix  # (dim, dim)
        min_sigma: floor on the standard deviations, > 0  # (dim,)

    Returns:
        the floored covariance  # (dim, dim)
    """
    cov_arr = np.array(cov, dtype=float)
    floor = np.asarray(min_sigma, dtype=float)
    if not np.all(floor > 0):
        raise OptimizerError(f"min_sigma must be > 0 everywhere, got {floor.tolist()}")
    diagonal = np.diag(cov_arr)
    if np.count_nonzero(cov_arr - np.diag(diagonal)) == 0:
        return np.diag(np.maximum(diagonal, floor**2))
    scaled = cov_arr / np.outer(floor, floor)
    eigenvalues, eigenvectors = np.linalg.eigh(scaled)
    if eigenvalues[0] >= 1.0:
        return cov_arr
    scaled = (eigenvectors * np.maximum(eigenvalues, 1.0)) @ eigenvectors.T
    floored = scaled * np.outer(floor, floor)
    return (floored + floored.T) / 2


def pibb_update(
    samples: ArrayLike,
    weights: ArrayLike,
    mean: ArrayLike,
    cov: ArrayLike,
    *,
    covariance: CovarianceUpdate = "decay",
    decay: float = 0.95,
    learning_rate: float = 1.0,
    min_sigma: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One PI^BB distribution update (eq. 9).

    ``mean <- sum_k p_k theta_k``. Covariance ``"decay"``: ``Sigma <- decay^2 Sigma``;
    ``"adapt"``: ``Sigma <- sum_k p_k (theta_k - mean_old)(theta_k - mean_old)^T`` (around the
    *old* mean, as in PI^2-CMA / DmpBbo's covariance adaptation), low-pass filtered as
    ``(1 - learning_rate) Sigma_old + learning_rate Sigma_new``. Then, if ``min_sigma`` is given,
    the floor of :func:`floor_covariance`.

    Nothing here assumes the samples were drawn from ``N(mean, cov)``: samples repaired after
    sampling (e.g. clipped into a box) are used as they are, both in the mean and, for ``"adapt"``,
    in the deviations ``theta_k - mean_old``.

    Args:
        samples: the evaluated samples theta_k (as evaluated, e.g. after clipping)  # (n, dim)
        weights: their weights p_k, summing to 1 (from :func:`pibb_weights`)  # (n,)
        mean: the mean the samples were drawn around  # (dim,)
        cov: the covariance they were drawn with  # (dim, dim)
        covariance: ``"decay"`` or ``"adapt"``.
        decay: the factor lambda in (0, 1] of ``"decay"`` (standard deviations shrink by it).
        learning_rate: in (0, 1], the weight of the new covariance in ``"adapt"`` (1: no filter).
        min_sigma: None for no floor, else a floor on the standard deviations  # () or (dim,)

    Returns:
        (new_mean, new_cov)  # (dim,), (dim, dim)
    """
    samples_arr = np.asarray(samples, dtype=float)
    weights_arr = np.asarray(weights, dtype=float)
    mean_arr = np.asarray(mean, dtype=float)
    cov_arr = np.asarray(cov, dtype=float)
    n, dim = samples_arr.shape
    if weights_arr.shape != (n,) or mean_arr.shape != (dim,) or cov_arr.shape != (dim, dim):
        raise OptimizerError(
            f"shape mismatch: samples {samples_arr.shape}, weights {weights_arr.shape} (expected "
            f"({n},)), mean {mean_arr.shape} (expected ({dim},)), cov {cov_arr.shape} "
            f"(expected ({dim}, {dim}))"
        )
    new_mean = weights_arr @ samples_arr
    if covariance == "decay":
        new_cov = decay**2 * cov_arr
    elif covariance == "adapt":
        deviations = samples_arr - mean_arr
        new_cov = (weights_arr[:, None] * deviations).T @ deviations
        new_cov = (new_cov + new_cov.T) / 2
        if learning_rate != 1.0:
            new_cov = (1.0 - learning_rate) * cov_arr + learning_rate * new_cov
    else:
        raise OptimizerError(
            f"covariance must be one of {', '.join(COVARIANCE_UPDATES)}; got {covariance!r}"
        )
    if min_sigma is not None:
        new_cov = floor_covariance(new_cov, as_vector("min_sigma", min_sigma, dim))
    return new_mean, new_cov


def _cov_sqrt(cov: NDArray[np.float64]) -> NDArray[np.float64]:
    """A matrix A with A A^T = cov: Cholesky, or a symmetric root if cov is only semi-definite."""
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        eigenvalues, eigenvectors = np.linalg.eigh(cov)
        return eigenvectors * np.sqrt(np.maximum(eigenvalues, 0.0))


@register("pibb")
class PIBB(Optimizer):
    """PI^BB (Stulp & Sigaud 2012; paper eq. 8, 9) with a full Gaussian search distribution.

    Each update samples ``popsize`` parameter vectors from ``N(mean, Sigma)``, weights them with
    :func:`pibb_weights` and updates with :func:`pibb_update`. ``Sigma`` starts as
    ``diag(sigma**2)``. The mean is the current best estimate.

    Args:
        mean: initial mean  # (dim,)
        sigma: initial standard deviation, one number or one per parameter  # () or (dim,)
        popsize: samples per update (default 10).
        eliteness: h of eq. 8 (default 10).
        covariance: ``"decay"`` (``Sigma <- decay^2 Sigma``) or ``"adapt"`` (reward-weighted
            covariance around the old mean).
        decay: lambda in (0, 1] for ``"decay"`` (default 0.95; DmpBbo's default is 0.8).
        learning_rate: in (0, 1], for ``"adapt"`` only: ``Sigma <- (1 - lr) Sigma + lr Sigma_rw``.
            The default 1 is the plain rule; with h = 10 it shrinks Sigma to the floor within a few
            updates (the weighted covariance of one or two elite samples), so on a 10-D sphere from
            3 * ones the median cost after 100 updates is ~40 at lr = 1 against ~0.003 at lr = 0.2.
        min_sigma: floor on the standard deviations, in both modes (see
            :func:`floor_covariance`); one number or one per parameter, >= 0 (0: no floor). None
            (default) means ``1e-3 * sigma``, which never binds within 100 updates of ``"decay"``
            with lambda = 0.95 but keeps ``"adapt"`` from collapsing onto a rank-deficient matrix.
        seed: int, explicit Generator, or None (see :class:`~optimizers.base.Optimizer`).
        bounds: optional ``(lower, upper)``; samples are clipped into them, so the mean (a convex
            combination of samples) stays inside too.
        repaired: ``"accept"`` (default) or ``"strict"``. With ``"accept"``, samples that the
            caller repaired before evaluating them (e.g. clipped into a box) are told as they are
            and the update is exactly :func:`pibb_update` on the told samples: the new mean is the
            weighted average of the evaluated samples, and ``"adapt"`` uses their deviations from
            the old mean. Inside a box (the optimiser's bounds or the caller's own), the mean then
            stays inside it. ``"strict"`` refuses such samples (see
            :meth:`~optimizers.base.Optimizer.tell`).
    """

    def __init__(
        self,
        mean: ArrayLike,
        sigma: ArrayLike,
        popsize: int = 10,
        eliteness: float = 10.0,
        covariance: CovarianceUpdate = "decay",
        decay: float = 0.95,
        learning_rate: float = 1.0,
        min_sigma: ArrayLike | None = None,
        seed: Seed = None,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        repaired: RepairedMode = "accept",
    ) -> None:
        super().__init__(mean, sigma, popsize, seed=seed, bounds=bounds, repaired=repaired)
        if covariance not in COVARIANCE_UPDATES:
            raise OptimizerError(
                f"covariance must be one of {', '.join(COVARIANCE_UPDATES)}; got {covariance!r}"
            )
        if not (is_number(eliteness) and eliteness > 0):
            raise OptimizerError(f"eliteness must be a finite number > 0, got {eliteness!r}")
        if not (is_number(decay) and 0 < decay <= 1):
            raise OptimizerError(f"decay must be a number in (0, 1], got {decay!r}")
        if not (is_number(learning_rate) and 0 < learning_rate <= 1):
            raise OptimizerError(f"learning_rate must be a number in (0, 1], got {learning_rate!r}")
        if covariance == "decay" and learning_rate != 1:
            raise OptimizerError(
                f"learning_rate={learning_rate!r} has no effect with covariance='decay'; "
                "use covariance='adapt' or leave learning_rate at 1"
            )
        self._learning_rate = float(learning_rate)
        self._eliteness = float(eliteness)
        self._covariance: CovarianceUpdate = covariance
        self._decay = float(decay)
        if min_sigma is None:
            self._min_sigma_option: list[float] | None = None
            self._min_sigma = 1e-3 * self._initial_sigma
        else:
            self._min_sigma = positive_vector("min_sigma", min_sigma, self.dim, allow_zero=True)
            if np.any(self._min_sigma == 0) and np.any(self._min_sigma > 0):
                raise OptimizerError(
                    "min_sigma must be 0 everywhere (no floor) or > 0 everywhere, got "
                    f"{self._min_sigma.tolist()}"
                )
            self._min_sigma_option = self._min_sigma.tolist()
        self._mean = self._initial_mean.copy()
        self._cov = np.diag(self._initial_sigma**2)
        self._cov_sqrt = _cov_sqrt(self._cov)

    @property
    def covariance(self) -> NDArray[np.float64]:
        """Current covariance of the search distribution (a copy)  # (dim, dim)."""
        return self._cov.copy()

    def _sample(self) -> NDArray[np.float64]:
        z = self._rng.standard_normal((self.popsize, self.dim))
        return self._mean + z @ self._cov_sqrt.T

    def _update(self, samples: NDArray[np.float64], costs: NDArray[np.float64]) -> None:
        # samples are the told ones (repaired or not): PI^BB averages whatever was evaluated.
        weights = pibb_weights(costs, self._eliteness)
        floor = self._min_sigma if np.any(self._min_sigma > 0) else None
        self._mean, self._cov = pibb_update(
            samples,
            weights,
            self._mean,
            self._cov,
            covariance=self._covariance,
            decay=self._decay,
            learning_rate=self._learning_rate,
            min_sigma=floor,
        )
        self._cov_sqrt = _cov_sqrt(self._cov)

    def _current_mean(self) -> NDArray[np.float64]:
        return self._mean

    def _current_sigma(self) -> NDArray[np.float64]:
        return np.sqrt(np.diag(self._cov))

    def _options(self) -> dict[str, Any]:
        return {
            "eliteness": self._eliteness,
            "covariance": self._covariance,
            "decay": self._decay,
            "learning_rate": self._learning_rate,
            "min_sigma": self._min_sigma_option,
        }

    def _algorithm_state(self) -> dict[str, Any]:
        return {"mean": self._mean.tolist(), "cov": self._cov.tolist()}

    def _load_algorithm_state(self, state: dict[str, Any]) -> None:
        self._mean = np.array(state["mean"], dtype=float)
        self._cov = np.array(state["cov"], dtype=float)
        self._cov_sqrt = _cov_sqrt(self._cov)
