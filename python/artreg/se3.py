"""SE(3) on numpy arrays: exponential, logarithm, right plus/minus, Jacobians.

Conventions (the same everywhere in artreg):

* a pose ``T`` is a 4x4 homogeneous matrix ``world_T_object``;
* a tangent vector ``xi = (v, w)`` puts translation first and rotation second;
* perturbations act on the right: ``plus(T, xi) = T @ exp(xi)`` and
  ``minus(T1, T2) = log(inv(T2) @ T1)``.

Every function takes one item (``(6,)`` tangent, ``(4, 4)`` pose, ``(3,)`` point) or a batch
with a leading axis ``(N, ...)``; two-argument functions broadcast a single item against a
batch. Batches are computed in Rust with the GIL released.

Input rules (:mod:`artreg._inputs`): float64 arrays of any strides are read as they are,
other real dtypes (float32, ints) are converted to float64 copies, lists and tuples are read
as float64, and anything else raises ``TypeError``; inputs are never modified. Values must be
finite, and a pose's rotation block must be orthonormal with ``max |R^T R - I| <= 1e-6`` and
``det R > 0``, and its bottom row ``[0, 0, 0, 1]`` within 1e-6; otherwise ``ValueError``
names the argument (and the batch item).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import _core
from artreg._inputs import as_core_array as _arg

__all__ = [
    "adjoint",
    "compose",
    "exp",
    "from_quaternion",
    "inverse",
    "left_jacobian",
    "left_jacobian_inverse",
    "log",
    "minus",
    "plus",
    "right_jacobian",
    "right_jacobian_inverse",
    "to_quaternion",
    "transform_points",
]

Array = NDArray[np.float64]


def exp(xi: ArrayLike) -> Array:
    """Exponential map from the tangent space to SE(3).

    Parameters
    ----------
    xi : array_like, shape (6,) or (N, 6)
        Tangent vectors ``(v, w)``.

    Returns
    -------
    ndarray, shape (4, 4) or (N, 4, 4)
        ``Exp(xi)``.
    """
    return _core.se3_exp(_arg(xi, "xi"))


def log(T: ArrayLike) -> Array:
    """Logarithmic map from SE(3) to the tangent space (rotation angle in [0, pi]).

    Parameters
    ----------
    T : array_like, shape (4, 4) or (N, 4, 4)
        Poses.

    Returns
    -------
    ndarray, shape (6,) or (N, 6)
        ``Log(T)`` as ``(v, w)``.
    """
    return _core.se3_log(_arg(T, "T"))


def plus(T: ArrayLike, xi: ArrayLike) -> Array:
    """Right plus, ``T (+) xi = T Exp(xi)``.

    Parameters
    ----------
    T : array_like, shape (4, 4) or (N, 4, 4)
    xi : array_like, shape (6,) or (N, 6)

    Returns
    -------
    ndarray, shape (4, 4) or (N, 4, 4)
    """
    return _core.se3_plus(_arg(T, "T"), _arg(xi, "xi"))


def minus(T1: ArrayLike, T2: ArrayLike) -> Array:
    """Right minus, ``T1 (-) T2 = Log(T2^-1 T1)``, so that ``plus(T2, minus(T1, T2)) = T1``.

    Parameters
    ----------
    T1, T2 : array_like, shape (4, 4) or (N, 4, 4)

    Returns
    -------
    ndarray, shape (6,) or (N, 6)
    """
    return _core.se3_minus(_arg(T1, "T1"), _arg(T2, "T2"))


def inverse(T: ArrayLike) -> Array:
    """Inverse pose, ``[R^T  -R^T t; 0 1]``.

    Parameters
    ----------
    T : array_like, shape (4, 4) or (N, 4, 4)

    Returns
    -------
    ndarray, shape (4, 4) or (N, 4, 4)
    """
    return _core.se3_inverse(_arg(T, "T"))


def compose(T1: ArrayLike, T2: ArrayLike) -> Array:
    """Composition ``T1 T2``.

    Parameters
    ----------
    T1, T2 : array_like, shape (4, 4) or (N, 4, 4)

    Returns
    -------
    ndarray, shape (4, 4) or (N, 4, 4)
    """
    return _core.se3_compose(_arg(T1, "T1"), _arg(T2, "T2"))


def adjoint(T: ArrayLike) -> Array:
    """Adjoint ``Ad_T = [R  [t]x R; 0  R]``, so that ``T Exp(xi) = Exp(Ad_T xi) T``.

    Parameters
    ----------
    T : array_like, shape (4, 4) or (N, 4, 4)

    Returns
    -------
    ndarray, shape (6, 6) or (N, 6, 6)
    """
    return _core.se3_adjoint(_arg(T, "T"))


def left_jacobian(xi: ArrayLike) -> Array:
    """Left Jacobian: ``Exp(xi + d) ~ Exp(J_l(xi) d) Exp(xi)`` for small ``d``.

    Parameters
    ----------
    xi : array_like, shape (6,) or (N, 6)

    Returns
    -------
    ndarray, shape (6, 6) or (N, 6, 6)
    """
    return _core.se3_left_jacobian(_arg(xi, "xi"))


def right_jacobian(xi: ArrayLike) -> Array:
    """Right Jacobian: ``Exp(xi + d) ~ Exp(xi) Exp(J_r(xi) d)``; ``J_r(xi) = J_l(-xi)``.

    Parameters
    ----------
    xi : array_like, shape (6,) or (N, 6)

    Returns
    -------
    ndarray, shape (6, 6) or (N, 6, 6)
    """
    return _core.se3_right_jacobian(_arg(xi, "xi"))


def left_jacobian_inverse(xi: ArrayLike) -> Array:
    """Inverse of :func:`left_jacobian`, in closed form.

    Parameters
    ----------
    xi : array_like, shape (6,) or (N, 6)

    Returns
    -------
    ndarray, shape (6, 6) or (N, 6, 6)
    """
    return _core.se3_left_jacobian_inverse(_arg(xi, "xi"))


def right_jacobian_inverse(xi: ArrayLike) -> Array:
    """Inverse of :func:`right_jacobian`, in closed form.

    Parameters
    ----------
    xi : array_like, shape (6,) or (N, 6)

    Returns
    -------
    ndarray, shape (6, 6) or (N, 6, 6)
    """
    return _core.se3_right_jacobian_inverse(_arg(xi, "xi"))


def transform_points(T: ArrayLike, points: ArrayLike) -> Array:
    """Apply poses to points, ``R p + t``.

    Parameters
    ----------
    T : array_like, shape (4, 4) or (N, 4, 4)
        One pose (applied to every point) or one pose per point.
    points : array_like, shape (3,) or (N, 3)
        One point (moved by every pose) or one point per pose.

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
    """
    return _core.se3_transform_points(_arg(T, "T"), _arg(points, "points"))


def from_quaternion(q: ArrayLike) -> Array:
    """Rotation matrices from quaternions ``[x, y, z, w]`` (scalar last, as SciPy and pybullet).

    Any non-zero norm is accepted and normalised; a norm below 1e-12 raises ``ValueError``.

    Parameters
    ----------
    q : array_like, shape (4,) or (N, 4)

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
    """
    return _core.so3_from_quaternion(_arg(q, "q"))


def to_quaternion(R: ArrayLike) -> Array:
    """Unit quaternions ``[x, y, z, w]`` with ``w >= 0`` of rotation matrices.

    Parameters
    ----------
    R : array_like, shape (3, 3) or (N, 3, 3)

    Returns
    -------
    ndarray, shape (4,) or (N, 4)
    """
    return _core.so3_to_quaternion(_arg(R, "R"))
