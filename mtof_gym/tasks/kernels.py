"""The DMP's basis: normalised Gaussian kernels over the phase, and their default placement."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["INTERSECTION_HEIGHT", "default_kernels", "normalised_kernels"]

FloatArray = NDArray[np.float64]

INTERSECTION_HEIGHT: float = 0.5
"""Height at which neighbouring fitted kernels intersect."""


def default_kernels(
    n_basis: int, x_min: float = 0.0, x_max: float = 1.0
) -> tuple[FloatArray, FloatArray]:
    """Kernel centres equally spaced on [x_min, x_max], neighbours intersecting at height 0.5.

    Args:
        n_basis: number of kernels (>= 1).
        x_min: lowest phase value of the data.
        x_max: highest phase value of the data.

    Returns:
        centres, sigma2: each shape (n_basis,). A single kernel gets ``sigma2 = 1`` (as DmpBbo);
        with normalised kernels its width has no effect anyway.
    """
    centres = np.linspace(x_min, x_max, n_basis)
    if n_basis > 1:
        spacing = centres[1] - centres[0]
        sigma2 = np.full(n_basis, spacing**2 / (-8.0 * math.log(INTERSECTION_HEIGHT)))
    else:
        sigma2 = np.ones(1)
    return centres, sigma2


def normalised_kernels(xs: FloatArray, centres: FloatArray, sigma2: FloatArray) -> FloatArray:
    """Normalised Gaussian activations phi_i(x), basis axis first: shape centres.shape + xs.shape.

    Args:
        xs: phases, shape (n,).
        centres: kernel centres, shape (..., n_basis); sigma2 likewise.

    Computed as a softmax of the log-activations: the same function where the activations are
    representable, and still finite (the nearest kernel dominates) where they all underflow.
    The basis axis comes first so that the reductions over it are elementwise over long arrays.
    """
    c = np.moveaxis(centres, -1, 0)[..., None]
    s2 = np.moveaxis(sigma2, -1, 0)[..., None]
    logits = (xs - c) ** 2
    logits *= -0.5 / s2
    logits -= logits.max(axis=0)
    w = np.exp(logits, out=logits)
    w /= w.sum(axis=0)
    return np.moveaxis(w, 0, -2)
