"""Typed stubs of the extension module ``saddle._saddle`` (crates/saddle-py/src). The
documented entry points are the wrappers in ``saddle/__init__.py``; these take float64
arrays of the right rank and plain values."""

import os
from typing import Any, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
PAPER_ATTACK_BUDGET: int

Matrix = npt.NDArray[np.float64]
Eigenvalues = npt.NDArray[np.complex128]
PathLike = Union[str, "os.PathLike[str]"]
Limit = Union[int, float, str]

class NoSolution(ArithmeticError):
    """No solution of the kind asked for: no stabilizing Riccati solution, gamma below
    gamma*, an unstable system's H-infinity norm. Bad input is a ValueError instead."""

def _care(a: Matrix, b: Matrix, q: Matrix, r: Matrix) -> Tuple[Matrix, Eigenvalues, Matrix]:
    """(X, L, G): CARE solution, closed-loop eigenvalues, gain."""

def _gare(
    a: Matrix, b: Matrix, d: Matrix, q: Matrix, r: Matrix, gamma: float
) -> Tuple[Matrix, Eigenvalues, Matrix, Matrix]:
    """(X, L, G, F): GARE solution, closed-loop eigenvalues, operator and adversary gains."""

def _gamma_star(
    a: Matrix, b: Matrix, d: Matrix, q: Matrix, r: Matrix, rtol: float
) -> Tuple[float, float, Matrix]:
    """(gamma*, the bracket's unsolvable end, the GARE solution at gamma*)."""

def _hinf_norm(a: Matrix, b: Matrix, c: Matrix, rtol: float) -> Tuple[float, float]:
    """(H-infinity norm, peak frequency in rad/s) of a stable (A, B, C)."""

def _value_check(
    critic_file: str,
    points: int,
    fraction: float,
    critics: Optional[list[str]],
    level: float,
    tail_tolerance: float,
    max_memory: Optional[Limit] = None,
    max_time: Optional[Limit] = None,
) -> dict[str, dict[str, Any]]:
    """Per critic: points, predicted, returned, median, interval, worst, diverged, under, and
    the same with a gare_ prefix."""

def _solve(
    problem: Union[PathLike, dict],
    method: str,
    seed: int,
    max_memory: Optional[Limit] = None,
    max_time: Optional[Limit] = None,
) -> dict[str, Any]:
    """The object `saddle solve --json` prints."""

def _fly(
    scenario: Union[PathLike, dict],
    duration: Optional[float] = None,
    max_memory: Optional[Limit] = None,
    max_time: Optional[Limit] = None,
) -> Tuple[list[str], Matrix, dict[str, Any]]:
    """(log columns, samples x columns, result.json's object)."""

def _sweep(
    file: Union[PathLike, dict],
    out: Optional[PathLike],
    threads: int,
    shard: Optional[str],
    format: Optional[str],
    resume: bool,
    force: bool,
    max_memory: Optional[Limit] = None,
    max_time: Optional[Limit] = None,
) -> dict[str, Any]:
    """out, total, planned, flown, from_journal, summary, manifest."""

def _paper(
    out: PathLike,
    duration: Optional[float],
    attenuation_duration: Optional[float],
    threads: int,
    seed: Optional[int],
    attack_budget: int,
) -> dict[str, Any]:
    """summary.json's object with the figures written under "figures"."""

def _learn(
    problem: Union[PathLike, dict],
    online: Optional[dict],
    method: str,
    seed: int,
    max_memory: Optional[Limit] = None,
    max_time: Optional[Limit] = None,
) -> Tuple[dict[str, Any], dict[str, npt.NDArray[np.float64]]]:
    """(the fields of `saddle solve --json`, the trace: t, state, critic, operator,
    adversary)."""

class _Env:
    """One vehicle of the tracking game, stepped a control period at a time
    (``saddle.envs.QuadTrackEnv`` wraps it; DESIGN.md §17)."""

    def __init__(
        self,
        scenario: Union[PathLike, dict],
        observe_reference: bool = False,
        residual: bool = False,
        agent_adversary: bool = False,
        initial_spread: Tuple[float, float] = (0.0, 0.0),
        adversary: Optional[str] = None,
        duration: Optional[float] = None,
    ) -> None: ...
    @property
    def observation_len(self) -> int: ...
    @property
    def adversary_len(self) -> int: ...
    @property
    def input_bound(self) -> list[float]: ...
    @property
    def gamma(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def duration(self) -> float: ...
    def reset(self, seed: Optional[int] = None) -> npt.NDArray[np.float64]: ...
    def step(
        self,
        action: npt.NDArray[np.float64],
        adversary: Optional[npt.NDArray[np.float64]] = None,
    ) -> Tuple[npt.NDArray[np.float64], float, bool, bool]: ...
    def repeat(self, action: list[float], n: int) -> Tuple[float, int]: ...
    def info(self) -> dict[str, Any]: ...

class _VecEnv:
    """``num_envs`` vehicles stepped in one call, with next-step autoreset
    (``saddle.envs.QuadTrackVectorEnv`` wraps it)."""

    def __init__(
        self,
        scenario: Union[PathLike, dict],
        num_envs: int,
        observe_reference: bool = False,
        residual: bool = False,
        agent_adversary: bool = False,
        initial_spread: Tuple[float, float] = (0.0, 0.0),
        adversary: Optional[str] = None,
        duration: Optional[float] = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def observation_len(self) -> int: ...
    @property
    def adversary_len(self) -> int: ...
    @property
    def input_bound(self) -> list[float]: ...
    @property
    def gamma(self) -> float: ...
    @property
    def dt(self) -> float: ...
    def reset(self, seed: Optional[int] = None) -> Matrix: ...
    def step(
        self,
        actions: Matrix,
        adversary: Optional[Matrix] = None,
    ) -> Tuple[
        Matrix,
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
    ]: ...
