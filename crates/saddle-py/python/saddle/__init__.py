"""saddle: online zero-sum-game (H-infinity) learning control with saturated actuators.

The package wraps the Rust library ``saddle-lab``: the solvers, flights of scenario files, the
online learner and Gymnasium environments of the adversarial quadrotor. Units are SI, angles
radians, arrays float64; the conventions are the README's (NED frame, state and input order).
"""

from __future__ import annotations

import numpy as _np

from . import _saddle
from ._saddle import NoSolution, __version__

__all__ = ["NoSolution", "__version__", "care"]


def _as_matrix(name: str, x) -> _np.ndarray:
    """``x`` as a 2-D float64 array; a scalar or 1-D input becomes a 1 x n row, as in
    python-control."""
    a = _np.asarray(x, dtype=_np.float64)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        a = a.reshape(1, -1)
    elif a.ndim != 2:
        raise ValueError(f"matrix {name}: expected 2 dimensions, found {a.ndim}")
    return a


def care(A, B, Q, R):
    """The continuous algebraic Riccati equation of LQR, python-control's ``care`` order.

    Solves ``A'X + XA - X B R^-1 B' X + Q = 0`` for the stabilizing ``X``.

    Returns ``(X, L, G)``: the solution ``X`` (n x n), the eigenvalues ``L`` of the closed
    loop ``A - B G`` (complex, n), and the gain ``G = R^-1 B' X`` (m x n).

    Raises ``ValueError`` for bad input (shapes, non-finite entries, ``R`` not positive
    definite) and :class:`NoSolution` when no stabilizing solution exists.
    """
    return _saddle._care(
        _as_matrix("A", A), _as_matrix("B", B), _as_matrix("Q", Q), _as_matrix("R", R)
    )


try:  # The Gymnasium environments, registered when gymnasium is installed.
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - exercised only without gymnasium
    pass
else:
    from . import envs as envs

    envs.register()
