"""Run-time solvers of the static equivalent, each owning its warm start (docs/physics.md §3.2).

A controller asks its solver for q̄(θ; q_d, K_q) once per evaluation point.  Two solvers:

* :class:`ChordSolver` — Newton on the joint loads (gravity-only or combined), cheap per call:
  a first-order predictor from the last q̄, a frozen Newton matrix refreshed by Newton–Schulz
  steps, only ``g(q)`` evaluated per step (see its docstring);
* :class:`IterativeSolver` — :func:`~.static.solve_static` (Newton with backtracking or the
  fixed point) from the last q̄: the cartesian load and ``method="fixed_point"``.

Warm start and the sequence of solves
-------------------------------------
Both keep, as workspace (not state): the last q̄ (the warm start), the chord solver's frozen
matrices, and the *problem* last solved (the bytes of θ, and of q_d and K_q when they enter)
with its solve.  :meth:`AbstractStaticSolver.solve` of the problem last solved returns that
solve unchanged.  This is part of the warm start, not a cache of the point (the network's
``ctx.cache`` is that): solving again from its own solution is not a no-op, it would drop the
"factorized at q̄" flag of the frozen matrix and, for variant C, polish once more.  A solve
depends on its start within the tolerance only, but LSODA amplifies such round-off (a 5e-14
change of x0 changes its step count by 25 %), so what matters for reproducible runs is *which*
solves are made: with this rule the sequence of solves is the sequence of distinct consecutive
problems the controller is asked about, whether or not the network caches the evaluation of a
point (``Network.caching``), and whatever the number of calls per point (outputs, powers,
storage, Jacobian) — the same sequence as with the one-entry memos the controller kept before.
A Jacobian by forward differences (variants C, cartesian) solves at the perturbed joint states,
and the next solve at the unperturbed point starts from the last of them.

>>> import numpy as np
>>> from phmassage.components.arm import FlexibleJointArm
>>> arm = FlexibleJointArm.bundled()
>>> solver = ChordSolver(arm, np.asarray(arm.params.stiffness, dtype=float))
>>> theta = np.array([0.0, 0.3, 0.0, 0.6])
>>> first = solver.solve(theta, None)
>>> solver.solve(theta.copy(), None) is first  # the problem last solved
True
>>> bool(first.residual <= 1e-13)
True
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from ..._records import new_record
from .laws import chord_slope, controller_kernels
from .static import (
    _MAX_ITER,
    STATIC_TOLERANCE,
    StaticEquivalent,
    arm_kernels,
    combined_load,
    gravity_load,
    newton_sensitivities,
    not_converged,
    singular_newton,
    solve_static,
)

__all__ = ["AbstractStaticSolver", "ChordSolver", "ChordState", "IterativeSolver"]


class AbstractStaticSolver(ABC):
    """Run-time solves of one static-equivalent problem, warm-started (see the module docstring).

    Parameters
    ----------
    arm : FlexibleJointArm
        Gravity and its derivative.
    k : ndarray (n,)
        Joint stiffness K (diagonal), N·m/rad.
    method : {"newton", "fixed_point"}
        Method of the run-time solves.
    tol : float
        Stopping tolerance ``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol``, rad.
    reads_setpoint : bool
        Whether the load depends on the setpoint (not for the gravity-only q̄_g).

    Attributes
    ----------
    warm_start : ndarray or None
        The last q̄ (read-only array), the start of the next solve without a better predictor.
    """

    def __init__(self, arm, k, *, method: str, tol: float, reads_setpoint: bool):
        self.arm = arm
        self.method = method
        self.tol = float(tol)
        self._k = k
        self._reads_setpoint = reads_setpoint
        self.warm_start: np.ndarray | None = None
        self._last_key: bytes | None = None
        self._last: StaticEquivalent | None = None
        self._kern = controller_kernels("python")

    def bind_kernels(self, kind: str) -> None:
        """Solve with the law kernels of `kind` (:mod:`.laws`; ``"python"`` before any bind)."""
        self._kern = controller_kernels(kind)

    def solve(self, theta: np.ndarray, setpoint, kq: np.ndarray | None = None) -> StaticEquivalent:
        """q̄ of (θ, setpoint, K_q) by the run-time method; the last solve if this is its problem.

        `theta`, `setpoint` (when the load reads it) and `kq` (K_q of a time-varying stiffness;
        None: the constant one) are float64 arrays.
        """
        if not self._reads_setpoint:
            key = theta.tobytes()
        elif kq is None:
            key = theta.tobytes() + setpoint.tobytes()
        else:
            key = theta.tobytes() + setpoint.tobytes() + kq.tobytes()
        if key == self._last_key:
            return self._last
        result = self._solve(theta, setpoint, kq)
        self._last_key, self._last = key, result
        return result

    @abstractmethod
    def _solve(self, theta, setpoint, kq) -> StaticEquivalent:
        """One run-time solve (leaves its q̄ as the warm start)."""

    @abstractmethod
    def load(self, setpoint, kq=None):
        """The load ``l(q)`` (:mod:`.static`) of a setpoint and K_q (None: the constant one)."""

    def solve_from(
        self, theta, setpoint, *, method: str, tol: float, initial_guess=None, kq=None
    ) -> StaticEquivalent:
        """:func:`~.static.solve_static` from `initial_guess` or the warm start (or θ).

        The solve with options of the controller's public helpers; its q̄ becomes the warm start.
        """
        if initial_guess is not None:
            q0 = np.array(initial_guess, dtype=float)
        else:
            q0 = (theta if self.warm_start is None else self.warm_start).copy()
        result = solve_static(self.load(setpoint, kq), self._k, theta, q0, method=method, tol=tol)
        self.warm_start = result.q_bar
        return result

    def sensitivity(self, q_bar: np.ndarray, kq: np.ndarray | None):
        """``((K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q or None)`` at q̄ (K_q: `kq`, None for q̄_g)."""
        return newton_sensitivities(self.arm, self._k, q_bar, kq)

    def gravity_at(self, q_bar):
        """g(q̄) (n,), N·m, of a q̄ this solver returned (array of its own)."""
        return self.arm.gravity(q_bar)

    def reset(self) -> None:
        """Forget the workspace (warm start, last problem): the next solve starts from θ."""
        self.warm_start = None
        self._last_key = self._last = None


class ChordState(NamedTuple):
    """Workspace of :class:`ChordSolver` after a solve (the next solve's predictor and matrix).

    Attributes
    ----------
    q_bar : ndarray (n,)
        The solution (the same read-only array as the solve's).
    c : ndarray (n,)
        The constant ``c`` of the residual ``a∘q + K⁻¹g(q) + c`` of that solve.
    a : ndarray (n,) or None
        ``a = 1 − K⁻¹K_q`` of a time-varying K_q, else None.
    MK, MKq : ndarray (n, n) or None
        The frozen ``(K + ∂l/∂q)⁻¹K`` and ``(K + ∂l/∂q)⁻¹K_q`` (None for q̄_g).
    kq : ndarray (n,) or None
        K_q of a time-varying stiffness at that solve.
    exact : bool
        The matrices were factorized at this very q̄ (they are the exact sensitivities).
    gravity : ndarray (n,) or None
        g(q̄) (computed by the solve for its last residual).
    """

    q_bar: np.ndarray
    c: np.ndarray
    a: np.ndarray | None
    MK: np.ndarray
    MKq: np.ndarray | None
    kq: np.ndarray | None
    exact: bool
    gravity: np.ndarray | None = None


class ChordSolver(AbstractStaticSolver):
    """Run-time Newton solve of ``θ = q̄ + K⁻¹l(q̄)`` for the joint loads (docs/physics.md §3.2).

    Parameters
    ----------
    arm : FlexibleJointArm
    k : ndarray (n,)
        Joint stiffness K (diagonal), N·m/rad.
    kq : ndarray (n,) or None
        The constant K_q of the combined load ``l = g − K_q(q − q_d)`` (variant A; K_q(0) of a
        time-varying one, passed per solve); None: the gravity-only load ``l = g``.
    tol : float
        Stopping tolerance, rad.
    polish : bool
        Once the tolerance is met, up to three more frozen-matrix steps while they halve the
        residual (round-off accuracy, so that a solve does not depend on its start): for
        variant C, whose Jacobian is differenced.

    Notes
    -----
    The stopping rule of :func:`~.static.solve_static` (``‖q̄ + K⁻¹l(q̄) − θ‖₂ ≤ tol``), cheaper
    per right-hand side:

    * the residual as ``r(q) = a∘q + K⁻¹g(q) + c`` (combined: ``a = 1 − K⁻¹K_q``,
      ``c = K⁻¹K_q q_d − θ``; gravity only: ``a = 1``, ``c = −θ``), one gravity evaluation and
      four elementwise operations per point;
    * start from the first-order predictor, one chord step from the last solution q̄_prev with
      the last frozen matrix ``(K + ∂l/∂q)⁻¹K``: as ``r_prev(q̄_prev) ≈ 0``,
      ``r(q̄_prev) ≈ c − c_prev (+ (a − a_prev)∘q̄_prev)``, when the step is small
      (‖Δq̄‖₂ ≤ 0.05 rad); otherwise from the warm start;
    * simplified Newton: steps ``−(K + ∂l/∂q)⁻¹K r`` with that frozen matrix as long as each
      reduces the residual tenfold; otherwise a Newton step with ``∂l/∂q`` at the current point
      (backtracking on the residual norm), whose inverse (:func:`~.static.newton_schulz_inverse`)
      becomes the new frozen matrix.  ``∂g/∂q`` only when the frozen matrix stops contracting;
    * after a solve that took two or more steps with an old frozen matrix, refactorize at the
      new q̄ (a matrix factorized during the solve is kept).

    With a time-varying K_q the frozen matrix may be that of an earlier K_q (a simplified Newton
    all the same).  The workspace after a solve is :attr:`state`.
    """

    def __init__(self, arm, k, kq=None, *, tol: float = STATIC_TOLERANCE, polish: bool = False):
        super().__init__(arm, k, method="newton", tol=tol, reads_setpoint=kq is not None)
        n = k.size
        self._n = n
        self._gravity = arm_kernels(arm).gravity
        self._kinv = 1.0 / k
        self._eye = np.eye(n)
        self._combined = kq is not None
        self._placeholder = np.zeros(n)  # the arguments a kernel does not read
        if kq is not None:
            self._kq = kq
            # (K⁻¹K_q, a = 1 − K⁻¹K_q) of the constant K_q, once (a time-varying K_q: per solve)
            self._kqk, self._a = chord_slope(kq, self._kinv)
            self._diag_dk = np.diag(k - kq)  # of K + ∂l/∂q = K − K_q + ∂g/∂q
        else:
            self._diag_dk = np.diag(k)
            self._kqk, self._a = self._placeholder, np.ones(n)  # r(q) = q + K⁻¹g(q) − θ: a = 1
        self._polish = bool(polish)
        self._state: ChordState | None = None

    def load(self, setpoint, kq=None):
        if not self._combined:
            return gravity_load(self.arm)
        return combined_load(self.arm, self._kq if kq is None else kq, setpoint)

    @property
    def state(self) -> ChordState | None:
        """The workspace left by the last solve (None before the first)."""
        return self._state

    def reset(self) -> None:
        super().reset()
        self._state = None

    def _solve(self, theta, setpoint, kq) -> StaticEquivalent:
        combined = self._combined
        variable = kq is not None and combined
        if combined and not variable:
            kq = self._kq
        ws = self._state
        kinv = self._kinv
        sp, kk = (setpoint, kq) if combined else (theta, kinv)  # read only when combined
        if ws is None:
            MK = MKq = None
            ph = self._placeholder
            a, c, q, predicted = self._kern.chord_start(
                theta, sp, kk, kinv, self._kqk, self._a, combined, variable, False, False, ph, ph, ph,
                self._eye,
            )  # fmt: skip
        else:
            MK, MKq = ws.MK, ws.MKq
            # r(q̄_prev) = r_prev(q̄_prev) + (a − a_prev)∘q̄_prev + c − c_prev, the first term within
            # the tolerance
            a_prev = ws.a if variable else None
            shift = a_prev is not None
            a, c, q, predicted = self._kern.chord_start(
                theta, sp, kk, kinv, self._kqk, self._a, combined, variable, True, shift, ws.q_bar, ws.c,
                a_prev if shift else ws.c, MK,
            )  # fmt: skip
        if not predicted:
            q = (theta if self.warm_start is None else self.warm_start).copy()
        # the chord iteration from q: each residual comes with the chord step from its point with
        # the frozen matrix of the moment (:func:`~.laws.chord_residual_step`, computed while the
        # solve has not stopped), the step the loop takes next if it takes one
        tol = self.tol
        gravity = self._gravity
        residual = self._kern.chord_residual_step  # r = K⁻¹g(q) + c + a∘q, ‖r‖, the step q − MK r
        stop = 0.01 * tol if self._polish else tol
        sloped = combined  # a = 1 of the gravity-only load is not read
        has_mk = MK is not None
        M = MK if has_mk else self._eye
        g = gravity(q)
        r, nr, s = residual(g, q, a, c, kinv, sloped, M, has_mk, stop)
        it = 0
        newton_here = False  # the frozen matrix was refactorized during this solve
        n_polish = 0
        while nr > stop:
            if nr <= tol:
                # converged: frozen-matrix steps while they still halve the residual, at most 3
                if not has_mk or n_polish >= 3:
                    break
                q_new = s
                g_new = gravity(q_new)
                r_new, nr_new, s_new = residual(g_new, q_new, a, c, kinv, sloped, M, has_mk, stop)
                if not nr_new < 0.5 * nr:
                    break
                q, g, r, nr, s = q_new, g_new, r_new, nr_new, s_new
                n_polish += 1
                continue
            if it >= _MAX_ITER["newton"]:
                raise not_converged(theta, nr, it, "newton", tol)
            it += 1
            if has_mk:
                q_new = s
                g_new = gravity(q_new)
                r_new, nr_new, s_new = residual(g_new, q_new, a, c, kinv, sloped, M, has_mk, stop)
                if nr_new <= 0.1 * nr or nr_new <= tol:
                    q, g, r, nr, s = q_new, g_new, r_new, nr_new, s_new
                    continue
                if nr_new < nr:
                    q, g, r, nr, s = q_new, g_new, r_new, nr_new, s_new
            # Newton step with the Jacobian at q; its inverse is the next frozen matrix
            MK, MKq, _ = self._matrices(q, kq, variable, MK, theta)
            M, has_mk = MK, True
            newton_here = True
            step = MK.dot(r)
            lam = 1.0
            for _ in range(30):  # backtracking on the residual norm
                q_new = q - lam * step
                g_new = gravity(q_new)
                r_new, nr_new, s_new = residual(g_new, q_new, a, c, kinv, sloped, M, has_mk, stop)
                if nr_new < nr or nr_new <= tol:
                    break
                lam *= 0.5
            q, g, r, nr, s = q_new, g_new, r_new, nr_new, s_new
        fresh = False
        if MK is None or (it >= 2 and not newton_here):
            # no factorization yet, or an old frozen one needed two or more steps: refresh it at
            # q̄, so that the next predictor is first-order accurate (a factorization made during
            # this solve is at a point within the tolerance's reach of q̄ and is kept)
            MK, MKq, fresh = self._matrices(q, kq, variable, MK, theta)
        q.setflags(write=False)
        self._state = new_record(
            ChordState, (q, c, a if variable else None, MK, MKq, kq.copy() if variable else None, fresh, g)
        )
        self.warm_start = q  # read-only; the solves copy their start
        return new_record(StaticEquivalent, (q, nr, it, "newton"))

    def _matrices(self, q, kq, variable, MK, theta):
        """``((K + ∂l/∂q)⁻¹K, (K + ∂l/∂q)⁻¹K_q or None, exact)`` at `q`, refreshed from `MK`."""
        combined = self._combined
        D = np.diag(self._k - kq) if variable else self._diag_dk  # K (− K_q), diagonal
        refresh = MK is not None
        A = self.arm.gravity_derivative(q)
        ok, MK_new, MKq_new = self._kern.newton_matrices(
            A, D, MK if refresh else self._eye, refresh, self._kinv, self._k, kq if combined else self._k,
            combined, self._eye,
        )  # fmt: skip
        if ok:
            return MK_new, (MKq_new if combined else None), False
        try:
            Minv = np.linalg.inv(A)
        except np.linalg.LinAlgError as exc:
            raise singular_newton(theta) from exc
        return Minv * self._k, (Minv * kq if combined else None), True

    def gravity_at(self, q_bar):
        """g(q̄) of the last solve when `q_bar` is its q̄ (the same array), else from the arm."""
        ws = self._state
        if ws is not None and ws.q_bar is q_bar:
            return ws.gravity
        return self._gravity(q_bar)

    def sensitivity(self, q_bar, kq):
        """As :meth:`AbstractStaticSolver.sensitivity`, from the workspace when exact at this q̄.

        Reused when the last solve's matrices were factorized at this very q̄ (the solve's own
        array); else factorized here and, for that q̄, left in the workspace (the next
        predictor's matrix, now exact).
        """
        ws = self._state
        same = ws is not None and ws.q_bar is q_bar
        if same and ws.exact:
            return ws.MK, ws.MKq
        MK, MKq = newton_sensitivities(self.arm, self._k, q_bar, kq)
        if same:
            self._state = ws._replace(MK=MK, MKq=MKq, exact=True)
        return MK, MKq


class IterativeSolver(AbstractStaticSolver):
    """Run-time solves by :func:`~.static.solve_static` from the warm start (cartesian, fixed point).

    Parameters as :class:`AbstractStaticSolver`, and `load_of`: ``load_of(setpoint, kq) -> load``
    (the outer loop's ``load``; a method or module-level function, so that the solver pickles).
    """

    def __init__(self, arm, k, load_of, *, method: str, tol: float, reads_setpoint: bool):
        super().__init__(arm, k, method=method, tol=tol, reads_setpoint=reads_setpoint)
        self._load_of = load_of

    def load(self, setpoint, kq=None):
        return self._load_of(setpoint, kq)

    def _solve(self, theta, setpoint, kq) -> StaticEquivalent:
        return self.solve_from(theta, setpoint, method=self.method, tol=self.tol, kq=kq)
