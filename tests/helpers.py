"""Test helpers: assertions that print both operands, finite differences."""

from __future__ import annotations

import numpy as np


def assert_close(actual, expected, *, rtol: float = 0.0, atol: float = 0.0, what: str = "value"):
    """Assert |actual − expected| ≤ atol + rtol·|expected| elementwise, printing both on failure."""
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    err = np.abs(a - e)
    bound = atol + rtol * np.abs(e)
    if not np.all(err <= bound):
        i = np.unravel_index(np.argmax(err - bound), err.shape) if err.ndim else ()
        raise AssertionError(
            f"{what}: max error {np.max(err):.3e} exceeds tolerance (rtol={rtol:g}, atol={atol:g}) "
            f"at index {i}\nactual:\n{a}\nexpected:\n{e}"
        )


def finite_difference_gradient(f, x, h: float = 1e-6) -> np.ndarray:
    """Central-difference gradient of a scalar function f at x."""
    x = np.asarray(x, dtype=float)
    g = np.zeros_like(x)
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        g[i] = (f(x + dx) - f(x - dx)) / (2 * h)
    return g


def finite_difference_jacobian(f, x, h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of a vector function f at x, shape (m, n)."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        cols.append((np.asarray(f(x + dx)) - np.asarray(f(x - dx))) / (2 * h))
    return np.stack(cols, axis=-1)


#: The report.json keys the tasks issue names (public API; spelled here, not imported from the library).
REPORT_KEYS = (
    "task",
    "scenario",
    "controller",
    "duration_s",
    "peak_normal_force_N",
    "mean_normal_force_N",
    "contact_fraction",
    "energy_dissipated_J",
    "ledger_residual_max_J",
    "ledger_residual_rel",
    "wall_time_s",
    "coupled_stable",
    "evidence",
)


# ---------------------------------------------------------------------------------------------- contract
#: The contract's defaults that a component may override for speed (phmassage.system).
CONTRACT_DEFAULTS = ("outputs", "state_derivative", "dissipated_power", "state_derivative_and_powers")


class _ByDefaults:
    """A component seen through the contract's defaults only: the reference of its overrides.

    ``state_derivative``, ``outputs`` and ``dissipated_power`` are the base-class defaults built
    from the five members (and ``feedthrough``); ``time_power`` and ``nonpassive_power`` are the
    component's own (they have no default to compare with).
    """

    def __init__(self, component):
        self.component = component

    def state_derivative(self, x, u, ctx=None):
        from phmassage.system import AbstractPHSystem

        return AbstractPHSystem.state_derivative(self.component, x, u, ctx)

    def outputs(self, x, u=None, ctx=None):
        from phmassage.system import AbstractPHSystem

        return AbstractPHSystem.outputs(self.component, x, u, ctx)

    def dissipated_power(self, x, u, ctx=None):
        from phmassage.system import AbstractPHSystem

        return AbstractPHSystem.dissipated_power(self.component, x, u, ctx)

    def time_power(self, x, ctx=None):
        return self.component.time_power(x, ctx)

    def nonpassive_power(self, x, u, ctx=None):
        return self.component.nonpassive_power(x, u, ctx)


def overridden_defaults(component) -> tuple[str, ...]:
    """The contract defaults (and ``local_jacobian``) that `component`'s class overrides."""
    from phmassage.system import AbstractPHSystem

    names = (*CONTRACT_DEFAULTS, "local_jacobian")
    return tuple(n for n in names if getattr(type(component), n) is not getattr(AbstractPHSystem, n))


def random_samples(component, rng, n: int = 5, *, x_scale=1.0, u_scale=1.0, ctx=None):
    """`n` samples ``(x, u, ctx)``: normal states and inputs of the given scales, one `ctx`."""
    return [
        (
            x_scale * rng.standard_normal(component.n_states),
            u_scale * rng.standard_normal(component.n_inputs),
            ctx,
        )
        for _ in range(n)
    ]


def assert_overrides_match_defaults(component, samples, *, rtol=1e-12, jacobian_rtol=1e-6) -> tuple:
    """Each contract default `component` overrides equals the default at every ``(x, u, ctx)``.

    The references are the base-class defaults built from the five members and ``feedthrough``
    (:class:`_ByDefaults`): ``outputs = gᵀ∂H + (S + P)u``, ``ẋ = (J − R)∂H + gu``,
    ``P_diss = ∂HᵀR∂H + uᵀPu``, ``state_derivative_and_powers`` as those with the component's
    time and non-passive powers, and ``local_jacobian`` as forward differences of the
    references (relative tolerance `jacobian_rtol` of the block's scale; other overrides to
    `rtol` of the value's scale, round-off).  Returns the names compared, so a test can say
    which overrides it covered.
    """
    from phmassage.linearization import fd_local_jacobian

    ref = _ByDefaults(component)
    names = overridden_defaults(component)
    n = component.n_states

    def close(actual, expected, tol, what):
        e = np.asarray(expected, dtype=float)
        atol = tol * max(1.0, float(np.max(np.abs(e)))) if e.size else 0.0
        assert_close(actual, e, rtol=tol, atol=atol, what=what)

    for k, (x, u, ctx) in enumerate(samples):
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        at = f"{type(component).__name__} at sample {k}"
        if "outputs" in names:
            close(component.outputs(x, u, ctx), ref.outputs(x, u, ctx), rtol, f"outputs, {at}")
        if "state_derivative" in names and n:
            close(component.state_derivative(x, u, ctx), ref.state_derivative(x, u, ctx), rtol, f"ẋ, {at}")
        if "dissipated_power" in names:
            diss = component.dissipated_power(x, u, ctx)
            close(diss, ref.dissipated_power(x, u, ctx), rtol, f"P_diss, {at}")
        if "state_derivative_and_powers" in names:
            xdot, diss, tp, npow = component.state_derivative_and_powers(x, u, ctx)
            if n:
                close(xdot, ref.state_derivative(x, u, ctx), rtol, f"fused ẋ, {at}")
            close(
                [diss, tp, npow],
                [ref.dissipated_power(x, u, ctx), ref.time_power(x, ctx), ref.nonpassive_power(x, u, ctx)],
                rtol,
                f"fused powers, {at}",
            )
        if "local_jacobian" in names:
            L = component.local_jacobian(x, u, ctx, {})
            F = fd_local_jacobian(ref, x, u, ctx, {})
            for block in ("fx", "fu", "yx", "yu", "px", "pu"):
                got = getattr(L, block)
                if got is not None:
                    close(got, getattr(F, block), jacobian_rtol, f"local_jacobian.{block}, {at}")
    return names
