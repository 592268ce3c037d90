"""What a network is made of, for readers: its wiring as text and as a Dirac structure."""

from __future__ import annotations

import numpy as np

__all__ = ["describe", "interconnection_dirac"]


def interconnection_dirac(port_index, connections, exported, rows=None):
    """The interconnection of all ports as a ``KernelDirac`` on the component-side variables.

    `port_index` maps every component port ``"component.port"`` to ``(slice, PowerPort)`` in
    component and port order (the slices of ``U``).  Each exported port gets its environment side
    ``"env:component.port"`` after them.  Each connection (and each export, with the environment
    as partner) contributes the rows ``f_a − f_b = 0`` and ``e_a + e_b = 0``; so
    ``EFᵀ + FEᵀ = 0`` and ``rank [F|E] = n``.  With elements, `rows` ``(ports, F, E)`` are the
    composed interconnection's rows on the non-exported ports (:mod:`.causality`), used in place
    of the `connections`' rows.
    """
    from ..dirac.kernel import KernelDirac

    dims = {full: port.dim for full, (_, port) in port_index.items()}
    offsets = {full: sl for full, (sl, _) in port_index.items()}
    j = sum(port.dim for _, port in port_index.values())
    for p in exported:
        d = port_index[p][1].dim
        offsets[f"env:{p}"] = slice(j, j + d)
        dims[f"env:{p}"] = d
        j += d
    n = j
    blocks_F, blocks_E = [], []
    pairs = [(p, f"env:{p}") for p in exported]
    if rows is None:
        pairs = list(connections) + pairs
    else:
        ports, Fr, Er = rows
        F = np.zeros((Fr.shape[0], n))
        E = np.zeros((Fr.shape[0], n))
        c = 0
        for p in ports:
            sl = offsets[p.full]
            F[:, sl] = Fr[:, c : c + p.dim]
            E[:, sl] = Er[:, c : c + p.dim]
            c += p.dim
        blocks_F.append(F)
        blocks_E.append(E)
    m = sum(2 * (offsets[a].stop - offsets[a].start) for a, _ in pairs)
    F = np.zeros((m, n))
    E = np.zeros((m, n))
    r = 0
    for a, b in pairs:
        sa, sb = offsets[a], offsets[b]
        d = sa.stop - sa.start
        idx = np.arange(d)
        F[r + idx, sa.start + idx] = 1.0
        F[r + idx, sb.start + idx] = -1.0
        E[r + d + idx, sa.start + idx] = 1.0
        E[r + d + idx, sb.start + idx] = 1.0
        r += 2 * d
    F = np.vstack(blocks_F + [F])
    E = np.vstack(blocks_E + [E])
    return KernelDirac(E, F, port_dims=dims)


def describe(
    components, layout, connections, exports, signal_connections, elements=None, bonds=(), causality=()
):
    """Components, elements, state layout with slices, and wiring, as text (``Network.describe``).

    `exports` maps each exported port to its source (None for zero input); `causality` is the
    lines of the causal plans (:meth:`.general.GeneralInputs.describe`), if any.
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
    if elements:
        lines.append("elements:")
        for name, el in elements.items():
            lines.append(f"  {name}: {el.describe()}")
    lines.append("state layout:")
    for name, size in layout.entries:
        sl = layout.slice(name)
        lines.append(f"  [{sl.start}:{sl.stop}] {name} ({size})")
    if connections or not bonds:
        lines.append("power connections (flow_out -> effort_out; f_a = f_b, e_a = -e_b):")
    for fo, eo in connections:
        lines.append(f"  {fo} <-> {eo}")
    if bonds:
        lines.append("element connections (f_a = f_b, e_a = -e_b):")
        for a, b in bonds:
            lines.append(f"  {a} <-> {b}")
    if exports:
        lines.append("exported ports:")
        for p, src in exports.items():
            lines.append(f"  {p} <- {'zero input' if src is None else getattr(src, '__name__', 'source')}")
    if signal_connections:
        lines.append("signals:")
        for out, inp in signal_connections:
            lines.append(f"  {out} -> {inp}")
    lines.extend(causality)
    return "\n".join(lines)
