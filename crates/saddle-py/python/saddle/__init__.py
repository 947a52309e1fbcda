"""saddle: online zero-sum-game (H-infinity) learning control with saturated actuators.

The package wraps the Rust library ``saddle-lab``: the solvers, flights of scenario files, the
online learner and Gymnasium environments of the adversarial quadrotor. Units are SI, angles
radians, arrays float64; the conventions are the README's (NED frame, state and input order).
"""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple, Union

import numpy as _np
from numpy.typing import ArrayLike

PathLike = Union[str, "os.PathLike[str]"]

from . import _saddle
from ._saddle import PAPER_ATTACK_BUDGET, NoSolution, __version__

__all__ = [
    "PAPER_ATTACK_BUDGET",
    "Flight",
    "Learned",
    "NoSolution",
    "Solution",
    "__version__",
    "care",
    "fly",
    "gamma_star",
    "gare",
    "hinf_norm",
    "learn",
    "linear_game",
    "lqr",
    "paper",
    "solve",
    "sweep",
    "value_check",
]


#: A resource limit: bytes or seconds as a number, or a size / duration as text.
Limit = Union[int, float, str]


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


def care(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
) -> Tuple[_np.ndarray, _np.ndarray, _np.ndarray]:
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


def lqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
) -> Tuple[_np.ndarray, _np.ndarray, _np.ndarray]:
    """The linear quadratic regulator, python-control's ``lqr`` signature and order.

    Minimises ``integral of x'Qx + u'Ru dt`` over ``x' = Ax + Bu`` with ``u = -Kx``.

    Returns ``(K, S, E)``: the gain ``K = R^-1 B' S`` (m x n), the stabilizing solution ``S``
    of the CARE ``A'S + SA - S B R^-1 B' S + Q = 0`` (n x n), and the closed-loop
    eigenvalues ``E`` of ``A - BK`` (complex, n).

    Raises ``ValueError`` for bad input and :class:`NoSolution` when no stabilizing solution
    exists.
    """
    X, L, G = _saddle._care(
        _as_matrix("A", A), _as_matrix("B", B), _as_matrix("Q", Q), _as_matrix("R", R)
    )
    return G, X, L


def gare(
    A: ArrayLike, B: ArrayLike, D: Optional[ArrayLike], Q: ArrayLike, R: ArrayLike, gamma: float
) -> Tuple[_np.ndarray, _np.ndarray, _np.ndarray, _np.ndarray]:
    """The game algebraic Riccati equation of the linear zero-sum game (the paper's HJI
    equation (22) for ``x' = Ax + Bu + Dd`` and cost ``x'Qx + u'Ru - gamma^2 |d|^2``).

    Solves ``A'X + XA + Q - X (B R^-1 B' - gamma^-2 D D') X = 0`` for the stabilizing
    ``X >= 0``.

    Returns ``(X, L, G, F)``: the solution ``X`` (n x n, the value ``V(x) = x'Xx``), the
    eigenvalues ``L`` of the closed loop ``A - BG + DF`` (complex, n), the operator's gain
    ``G = R^-1 B' X`` (m x n, ``u = -Gx``, eq. (20)) and the adversary's gain
    ``F = gamma^-2 D' X`` (p x n, ``d = Fx``, eq. (21)). The first three are :func:`care`'s,
    in its order; with ``D`` of zero columns the equation is the CARE.

    Raises ``ValueError`` for bad input (shapes, ``R`` not positive definite, ``gamma`` not
    positive) and :class:`NoSolution` when no stabilizing ``X >= 0`` exists (for a
    stabilizable, detectable game: ``gamma`` below :func:`gamma_star`).
    """
    return _saddle._gare(
        _as_matrix("A", A),
        _as_matrix("B", B),
        _as_columns("D", D, A),
        _as_matrix("Q", Q),
        _as_matrix("R", R),
        float(gamma),
    )


def gamma_star(
    A: ArrayLike,
    B: ArrayLike,
    D: Optional[ArrayLike],
    Q: ArrayLike,
    R: ArrayLike,
    rtol: float = 1e-7,
) -> Tuple[float, float, _np.ndarray]:
    """The optimal attenuation level gamma*: the smallest ``gamma`` for which :func:`gare` has
    a stabilizing solution ``X >= 0`` (the H-infinity gain of the paper's Section III).

    Found by bisection on the solvability of the GARE, stopped when the bracket is narrower
    than ``rtol`` times its upper end. Returns ``(gamma, lower, X)``: gamma* (the bracket's
    solvable end), the bracket's unsolvable end (0 when gamma* is 0), and the GARE solution
    at ``gamma``. With no adversary (``D`` zero) gamma* is 0 and ``X`` the CARE's solution.

    Raises ``ValueError`` for bad input and :class:`NoSolution` when no ``gamma`` is
    solvable (the CARE itself has no stabilizing solution).
    """
    return _saddle._gamma_star(
        _as_matrix("A", A),
        _as_matrix("B", B),
        _as_columns("D", D, A),
        _as_matrix("Q", Q),
        _as_matrix("R", R),
        float(rtol),
    )


def hinf_norm(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, rtol: float = 1e-12
) -> Tuple[float, float]:
    """The H-infinity norm ``sup_w sigma_max(C (jwI - A)^-1 B)`` of a stable system
    ``x' = Ax + Bw, z = Cx`` (no feed-through), the largest gain ``|z|_2 / |w|_2`` over
    finite-energy inputs.

    Computed to relative accuracy ``rtol`` (``1e-15 <= rtol <= 1e-3``) by Bruinsma and
    Steinbuch's iteration on the imaginary-axis eigenvalues of the Hamiltonian. Returns
    ``(gain, frequency)``: the norm (the certified upper end of the final bracket) and the
    frequency of the peak, rad/s (0 for a peak at DC), as python-control's ``linfnorm``.

    Raises ``ValueError`` for bad input and :class:`NoSolution` when ``A`` is not Hurwitz
    (the gain is unbounded).
    """
    return _saddle._hinf_norm(
        _as_matrix("A", A), _as_matrix("B", B), _as_matrix("C", C), float(rtol)
    )


def _as_columns(name: str, x, A) -> _np.ndarray:
    """``x`` as an n x p matrix; ``None`` or an empty input is n x 0 (no adversary)."""
    if x is None:
        n = _np.asarray(A).shape[0] if _np.ndim(A) else 1
        return _np.zeros((n, 0))
    a = _np.asarray(x, dtype=_np.float64)
    if a.size == 0:
        n = _np.asarray(A).shape[0] if _np.ndim(A) else 1
        return _np.zeros((n, 0))
    if a.ndim == 1:
        return a.reshape(-1, 1)
    return _as_matrix(name, a)


# Fields of `saddle solve --json` that are vectors or matrices: numpy arrays here.
_SOLUTION_ARRAYS = ("weights", "P", "initial_weights")


class Solution:
    """The result of :func:`solve` or :func:`learn`: the fields of ``saddle solve --json``,
    with ``weights``, ``P`` and ``initial_weights`` as float64 arrays.

    Fields: ``problem`` (name), ``method``, ``basis`` (critic terms, ``x1^2``, ``x1*x2``,
    ...), ``weights`` (one per term; a quadratic basis's are ``P_ii`` and ``2 P_ij``),
    ``P`` (linear problems: ``V(x) = x'Px``; else ``None``), ``gamma_star``, ``residual``
    (the method's own), ``hji_residual`` (the same check for every method), ``converged``,
    ``status`` (``"converged"``, ``"not converged: ..."``, ``"diverged at t = ...: ..."``),
    ``iterations``, ``seed``, ``initial_weights``, ``rel_error`` and
    ``initial_rel_error`` (against the problem's ``[answer]``), ``wall_time_s`` (s),
    ``diagnostics`` (name to value; ``None`` for a non-finite value), ``integrator``,
    ``stop`` and ``initial_policy``. A field a method does not report is ``None``.
    :meth:`to_dict` gives the JSON object itself.
    """

    def __init__(self, fields: dict):
        self._fields = dict(fields)
        for key, value in fields.items():
            if key in _SOLUTION_ARRAYS and value is not None:
                value = _np.asarray(value, dtype=_np.float64)
            setattr(self, key, value)

    def to_dict(self) -> dict:
        """The fields as ``saddle solve --json`` writes them (lists, not arrays)."""
        return dict(self._fields)

    def __repr__(self) -> str:
        return (
            f"Solution(problem={self.problem!r}, method={self.method!r}, "
            f"status={self.status!r}, weights={self.weights!r})"
        )


def solve(
    problem: Union[PathLike, dict],
    method: str = "riccati",
    seed: int = 0,
    *,
    max_memory: Limit = "8GiB",
    max_time: Limit = "24h",
) -> Solution:
    """Solves a problem as ``saddle solve FILE --method M --seed S`` does.

    ``problem`` is a path to a problem file or a dict in the problem-file schema
    (``problems/README.md``: ``{"problem": {"kind": "linear", "A": ..., ...}, "online":
    {...}}``; numpy arrays are accepted as values). ``method`` is ``"riccati"``, ``"pi"``
    (policy iteration), ``"online"``, ``"online-paper"`` or ``"online-sync"``; ``seed``
    seeds the online methods (same problem and seed, bit-identical result).

    Returns a :class:`Solution`. A run that did not converge or that diverged is a status.
    Raises ``ValueError`` with the command line's message (file, dotted field, reason) for
    bad input or a method that does not apply, :class:`NoSolution` when the solver finds no
    solution, and ``RuntimeError`` for another failure of the method.

    ``max_memory`` (bytes, or a size such as ``"16GiB"``) and ``max_time`` (seconds, or a
    duration such as ``"30min"`` or ``"inf"``) are the command line's ``--max-memory`` and
    ``--max-time``: a request estimated above them is refused with a ``ValueError`` naming
    the key that drives it, before anything is allocated.
    """
    return Solution(_saddle._solve(problem, str(method), int(seed), max_memory, max_time))


class Flight:
    """One flight of a scenario (:func:`fly`).

    ``log``: the log's columns (the CSV log's names: ``t``, ``x ... r``, ``x_d ...``,
    ``e_x ...``, ``u_T ...``, ``ud_T ...``, ``uo_T ...``, ``ua_1 ... ua_6``,
    ``thrust_1 ...``, ``tilt_deg``, ``value``, ``cost_integral``, ``ua_energy``, and
    ``meas_x ...`` when recorded), SI units, radians unless the name says ``deg``, NED
    frame; a dict of float64 arrays or a pandas DataFrame (``value`` is NaN where the
    controller has no value estimate). ``metrics``, ``status`` (``"completed"``,
    ``"diverged"`` or ``"crashed"``) and ``diagnostic`` (empty when completed) are
    ``result.json``'s, which ``result`` holds whole (its ``log`` is ``None``: nothing is
    written).
    """

    def __init__(self, columns, data, result: dict, log_format: str):
        self.columns = list(columns)
        self.result = result
        self.metrics = result["metrics"]
        self.status = result["status"]
        self.diagnostic = result["diagnostic"]
        if log_format == "pandas":
            import pandas

            self.log = pandas.DataFrame(data, columns=self.columns)
        else:
            self.log = {name: data[:, i].copy() for i, name in enumerate(self.columns)}

    def __repr__(self) -> str:
        return f"Flight(name={self.result['name']!r}, status={self.status!r})"


def _log_format(log: str) -> str:
    if log not in ("auto", "numpy", "pandas"):
        raise ValueError(f"log: expected 'auto', 'numpy' or 'pandas', found {log!r}")
    if log != "auto":
        return log
    try:
        import pandas  # noqa: F401
    except ImportError:
        return "numpy"
    return "pandas"


def fly(
    scenario: Union[PathLike, dict],
    duration: Optional[float] = None,
    log: str = "auto",
    *,
    max_memory: Limit = "8GiB",
    max_time: Limit = "24h",
) -> Flight:
    """Flies one scenario as ``saddle run`` does, keeping the log in memory.

    ``scenario`` is a path, the name of a shipped scenario (``"paper/main"``, ``"hover-hinf"``;
    ``saddle scenarios`` lists them) or a dict in the scenario schema (``saddle scenarios
    --defaults``; numpy arrays are accepted as values). ``duration`` (s) replaces the file's
    ``sim.duration`` and the metrics window becomes ``min(window, duration / 2)``, as
    ``saddle run --duration``. ``log`` chooses the log's form: ``"pandas"`` (a DataFrame),
    ``"numpy"`` (a dict of arrays), or ``"auto"`` (a DataFrame when pandas is installed).

    Returns a :class:`Flight`. A diverged or crashed flight is a status, not an exception.
    Raises ``ValueError`` for an invalid scenario (the command line's message naming the
    dotted field) and ``RuntimeError`` when the flight cannot be built (a Riccati solve, an
    infeasible reference).

    ``max_memory`` (bytes, or a size such as ``"16GiB"``) and ``max_time`` (seconds, or a
    duration such as ``"30min"`` or ``"inf"``) are the command line's ``--max-memory`` and
    ``--max-time``: a request estimated above them is refused with a ``ValueError`` naming
    the key that drives it, before anything is allocated.
    """
    fmt = _log_format(log)
    d = None if duration is None else float(duration)
    columns, data, result = _saddle._fly(scenario, d, max_memory, max_time)
    return Flight(columns, data, result, fmt)


def sweep(
    file: Union[PathLike, dict],
    out: Optional[PathLike] = None,
    threads: int = 0,
    shard: Optional[str] = None,
    format: Optional[str] = None,
    resume: bool = False,
    force: bool = False,
    *,
    max_memory: Limit = "8GiB",
    max_time: Limit = "24h",
) -> Dict[str, Any]:
    """Flies every run of a scenario's ``[sweep]`` as ``saddle sweep`` does, writing the
    same folder (``results.csv`` or ``.parquet``, ``timings.csv``, ``sweep.json``, the
    journal and the runs' logs).

    ``file``: a path, a shipped name or a dict; ``out``: the folder (default
    ``out/<name>``); ``threads``: worker threads (0: one per core); ``shard``: ``"I/N"``;
    ``format``: ``"csv"``, ``"parquet"`` or ``"both"``; ``resume`` / ``force``: as the
    flags. Returns a dict: ``out``, ``total`` (runs of the sweep), ``planned`` (of the
    shard), ``flown``, ``from_journal``, ``summary`` (the command's last line) and
    ``manifest`` (``sweep.json``'s object). Diverged runs are statuses in the table.
    Raises ``ValueError`` when the command would exit 2 (bad file, unusable folder) and
    ``RuntimeError`` when it would exit 1 (a failed run, an unwritable journal). Ctrl-C stops
    it as it stops the command: no run starts after it, the runs in flight finish, the tables
    of the finished runs are written, then ``KeyboardInterrupt`` is raised (``resume=True``
    flies the rest).

    ``max_memory`` (bytes, or a size such as ``"16GiB"``) and ``max_time`` (seconds, or a
    duration such as ``"30min"`` or ``"inf"``) are the command line's ``--max-memory`` and
    ``--max-time``: a request estimated above them is refused with a ``ValueError`` naming
    the key that drives it, before anything is allocated.
    """
    return _saddle._sweep(
        file,
        None if out is None else str(out),
        int(threads),
        None if shard is None else str(shard),
        None if format is None else str(format),
        bool(resume),
        bool(force),
        max_memory,
        max_time,
    )


def paper(
    out: PathLike = "out/paper",
    duration: Optional[float] = None,
    attenuation_duration: Optional[float] = None,
    threads: int = 0,
    seed: Optional[int] = None,
    attack_budget: int = PAPER_ATTACK_BUDGET,
) -> Dict[str, Any]:
    """Runs the paper's experiments (Section VI) as ``saddle paper`` does: logs, figures,
    ``summary.json`` and ``report.md`` under ``out``.

    ``duration`` (s) of every mission (the files': 60 s), ``attenuation_duration`` (s) of the
    attenuation test (30 s), ``threads`` (0: one per core), ``seed`` (the files': 2026) and
    ``attack_budget`` (flights of the attack study per controller; 0: none). Returns
    ``summary.json``'s object, with the paths written under ``"figures"``. Ctrl-C stops it
    between runs: the runs in flight finish (their logs are kept), nothing else is written,
    and ``KeyboardInterrupt`` is raised.
    """
    return _saddle._paper(
        str(out),
        None if duration is None else float(duration),
        None if attenuation_duration is None else float(attenuation_duration),
        int(threads),
        None if seed is None else int(seed),
        int(attack_budget),
    )


def value_check(
    critic_file: PathLike = "shipped",
    points: int = 100,
    fraction: float = 1.0,
    critic: Optional[Union[str, list]] = None,
    level: float = 0.95,
    tail_tolerance: float = 1e-6,
    *,
    max_memory: Limit = "8GiB",
    max_time: Limit = "24h",
) -> Dict[str, Dict[str, Any]]:
    """Compares a critic file's value with the rollout return of its own greedy pair at
    held-out points of the mission envelope, as ``saddle value-check`` does.

    ``critic_file``: a path, or a shipped file's keyword (``"shipped"``, ``"shipped-huber"``).
    ``points`` held-out points (the file's seed's held-out stream; the first 100 are those
    ``saddle paper`` checks) of ``fraction`` of the envelope. ``critic``: ``"plain"``,
    ``"kinematic"``, ``"unactuated"`` or a list of them (default: every one the file holds).
    ``tail_tolerance``: a rollout stops once the remaining value, estimated by the GARE form,
    is below this fraction of its return so far (``saddle paper``'s study uses ``1e-4``).
    Returns a dict keyed by critic, each a dict: ``points`` (points x 12), ``predicted``
    (``V(e0)``) and ``returned`` (the return, ``inf`` where the rollout left the game's domain),
    ``median`` and ``worst`` relative errors, ``interval`` (the ``level`` distribution-free
    interval of the median over the envelope, or ``None`` with too few points), ``diverged``
    and ``under`` (points where ``(1 + 5 %) V(e0) < J``), then the same keys prefixed ``gare_``
    for the hover GARE quadratic rolled out with its own pair. Raises ``ValueError`` for a bad
    value, an unreadable file, or a critic the file does not hold, and for a check whose
    estimated memory or time is above ``max_memory`` or ``max_time`` (as :func:`fly`).
    """
    if isinstance(critic, str):
        critic = [critic]
    return _saddle._value_check(
        os.fspath(critic_file),
        int(points),
        float(fraction),
        None if critic is None else [str(c) for c in critic],
        float(level),
        float(tail_tolerance),
        max_memory,
        max_time,
    )


def _rows(name: str, x):
    return _as_matrix(name, x).tolist()


def linear_game(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    D: Optional[ArrayLike] = None,
    gamma: Optional[float] = None,
    x0: Optional[ArrayLike] = None,
    name: Optional[str] = None,
) -> Dict[str, Any]:
    """A linear problem in the problem-file schema, as a dict for :func:`solve` and
    :func:`learn`: ``x' = Ax + Bu (+ Dd)`` with cost ``x'Qx + u'Ru (- gamma^2 |d|^2)``.

    ``D`` and ``gamma`` go together (an adversary needs its attenuation level); ``x0`` is
    the start of online runs (default 1 in every state).
    """
    p = {"kind": "linear", "A": _rows("A", A), "B": _rows("B", B)}
    if D is not None:
        p["D"] = _as_columns("D", D, A).tolist()
    p["Q"] = _rows("Q", Q)
    p["R"] = _rows("R", R)
    if gamma is not None:
        p["gamma"] = float(gamma)
    if x0 is not None:
        p["x0"] = _np.asarray(x0, dtype=_np.float64).ravel().tolist()
    if name is not None:
        p["name"] = str(name)
    return {"problem": p}


class Learned(Solution):
    """The result of :func:`learn`: a :class:`Solution` (the final weights, status and
    diagnostics: ``t_end``, ``stack_hji_residual``, ``weight_change``, ``stack_len``,
    ``stack_rank``, ``stack_sigma_min``, ``stack_condition``, ``ridge``) and the run's
    ``trace``: a dict of ``t`` (s, T), ``state`` (T x n), ``critic`` (T x L, ``W_c``),
    ``operator`` and ``adversary`` (the actors' weights, T x 0 for greedy actors), recorded
    at ``t = 0`` and after every integrator step (RK4) or interval between the learner's
    schedule instants (Dopri5).
    """

    def __init__(self, fields: dict, trace: dict):
        super().__init__(fields)
        self.trace = trace

    def __repr__(self) -> str:
        return (
            f"Learned(problem={self.problem!r}, status={self.status!r}, "
            f"weights={self.weights!r}, samples={len(self.trace['t'])})"
        )


def learn(
    problem: Union[PathLike, dict, None] = None,
    *,
    A: Optional[ArrayLike] = None,
    B: Optional[ArrayLike] = None,
    Q: Optional[ArrayLike] = None,
    R: Optional[ArrayLike] = None,
    D: Optional[ArrayLike] = None,
    gamma: Optional[float] = None,
    x0: Optional[ArrayLike] = None,
    method: str = "online",
    seed: int = 0,
    max_memory: Limit = "8GiB",
    max_time: Limit = "24h",
    **learner: Any,
) -> Learned:
    """Learns a game online (the paper's Algorithm 2) and reads back the weights, the
    diagnostics and the trace.

    The game is ``problem`` (a problem file's path or a dict in its schema, nonlinear games
    included) or, without it, the matrices ``A, B, Q, R`` (and ``D, gamma, x0``) of
    :func:`linear_game`. The learner's configuration is the problem's ``[online]`` table
    with the keyword arguments laid over it: the same keys (``problems/README.md``), nested
    tables as dicts, e.g. ``alpha=2.0, run={"duration": 40.0}, stack={"capacity": 30},
    exploration={"amplitude": 0.5}, integrator="rk4", stop="horizon"``. ``method`` is
    ``"online"`` or ``"online-paper"``; ``seed`` seeds the initial weights and the
    exploration.

    Returns a :class:`Learned`. Non-convergence and divergence are statuses. Raises
    ``ValueError`` for bad input, naming the field (``online.run.duration``, ...).

    ``max_memory`` (bytes, or a size such as ``"16GiB"``) and ``max_time`` (seconds, or a
    duration such as ``"30min"`` or ``"inf"``) are the command line's ``--max-memory`` and
    ``--max-time``: a request estimated above them is refused with a ``ValueError`` naming
    the key that drives it, before anything is allocated.
    """
    if problem is None:
        if A is None or B is None or Q is None or R is None:
            raise ValueError("learn: give a problem, or the matrices A, B, Q and R")
        problem = linear_game(A, B, Q, R, D=D, gamma=gamma, x0=x0)
    elif any(v is not None for v in (A, B, Q, R, D, gamma, x0)):
        raise ValueError("learn: give a problem or matrices, not both")
    fields, trace = _saddle._learn(
        problem, learner, str(method), int(seed), max_memory, max_time
    )
    return Learned(fields, trace)


try:  # The Gymnasium environments, registered when gymnasium is installed.
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - exercised only without gymnasium
    pass
else:
    from . import envs as envs

    envs.register()
