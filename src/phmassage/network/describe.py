"""What a network is made of, for readers: its wiring as text and as a Dirac structure."""

from __future__ import annotations

import numpy as np

__all__ = ["describe", "interconnection_dirac"]


def interconnection_dirac(port_index, connections, exported):
    """The junction of all `connections` and `exported` ports as a ``KernelDirac``.

    `port_index` maps every component port ``"component.port"`` to ``(slice, PowerPort)`` in
    component and port order (the slices of ``U``).  Each exported port gets its environment side
    ``"env:component.port"`` after them.  Each connection (and each export, with the environment
    as partner) contributes the rows ``f_a − f_b = 0`` and ``e_a + e_b = 0``; so
    ``EFᵀ + FEᵀ = 0`` and ``rank [F|E] = n``.
    """
    from ..dirac.kernel import KernelDirac

    dims = {full: port.dim for full, (_, port) in port_index.items()}
    offsets = dict(port_index)
    j = sum(port.dim for _, port in port_index.values())
    for p in exported:
        d = port_index[p][1].dim
        offsets[f"env:{p}"] = (slice(j, j + d), None)
        dims[f"env:{p}"] = d
        j += d
    n = j
    pairs = list(connections) + [(p, f"env:{p}") for p in exported]
    F = np.zeros((n, n))
    E = np.zeros((n, n))
    r = 0
    for a, b in pairs:
        sa, sb = offsets[a][0], offsets[b][0]
        d = sa.stop - sa.start
        idx = np.arange(d)
        F[r + idx, sa.start + idx] = 1.0
        F[r + idx, sb.start + idx] = -1.0
        E[r + d + idx, sa.start + idx] = 1.0
        E[r + d + idx, sb.start + idx] = 1.0
        r += 2 * d
    return KernelDirac(E, F, port_dims=dims)


def describe(components, layout, connections, exports, signal_connections) -> str:
    """Components, state layout with slices, and wiring, as text (``Network.describe``).

    `exports` maps each exported port to its source (None for zero input).
    """
    lines = [f"Network: {len(components)} components, {layout.n} states"]
    lines.append("components:")
    for name, comp in components.items():
        extra = []
        if comp.has_feedthrough:
            extra.append("feedthrough")
        if comp.modes:
            extra.append("modes " + "/".join(comp.modes))
        lines.append(f"  {name}: {type(comp).__name__}" + (f" ({', '.join(extra)})" if extra else ""))
        for p in comp.ports:
            lines.append(f"    port {p.causality:10s} {p.describe()}")
        for sp in comp.signal_outputs:
            lines.append(f"    signal out {sp.name} (size {sp.size})")
        for sp in comp.signal_inputs:
            lines.append(f"    signal in  {sp.name} (size {sp.size})")
    lines.append("state layout:")
    for name, size in layout.entries:
        sl = layout.slice(name)
        lines.append(f"  [{sl.start}:{sl.stop}] {name} ({size})")
    lines.append("power connections (flow_out -> effort_out; f_a = f_b, e_a = -e_b):")
    for fo, eo in connections:
        lines.append(f"  {fo} <-> {eo}")
    if exports:
        lines.append("exported ports:")
        for p, src in exports.items():
            lines.append(f"  {p} <- {'zero input' if src is None else getattr(src, '__name__', 'source')}")
    if signal_connections:
        lines.append("signals:")
        for out, inp in signal_connections:
            lines.append(f"  {out} -> {inp}")
    return "\n".join(lines)
