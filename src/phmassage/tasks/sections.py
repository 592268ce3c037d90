"""Task-specific sections of a run's report: the taps of tapping, the rolling figures of rolling.

:func:`task_section` is what :func:`phmassage.tasks.report.analyze` calls: for a tapping run the
per-tap table (:mod:`phmassage.tasks.tapping_report`), for a rolling run the slip, spin and
rolling-resistance figures (:mod:`phmassage.tasks.rolling_report`), None otherwise.  A
:class:`TaskSection` carries what the report adds: a ``report.json`` key with its data, a
markdown section, evidence checks, and the names of the generic task checks it replaces (a tap
is not in contact most of the time, so the positive-force check of pressing does not apply).

:func:`contact_samples` evaluates the contact element's
:class:`~phmassage.components.interface.ContactState` at saved samples from the network alone
(its port inputs and the pose signals its publishers send).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "TaskSection",
    "ContactSample",
    "task_section",
    "add_task_section",
    "contact_samples",
    "partner_component",
    "check",
]


class TaskSection(NamedTuple):
    """What a task adds to its report."""

    key: str  # report.json key
    data: object  # JSON-able data under `key`
    markdown: str  # a markdown section (starts with "## ")
    summary: str  # one or two lines for the terminal summary
    evidence: list  # extra evidence checks (dicts as :func:`check` builds)
    replaces: tuple  # names of generic task checks that do not apply


def check(name: str, value, passed, criterion: str, *, stability: bool = True, assessed: bool = True) -> dict:
    """One evidence row of a report (``stability``: whether it counts for coupled stability).

    A task target the run holds too few samples to judge has ``assessed`` false: it reads "not
    assessed" and ``passed`` is false (the row carries the key ``"assessed"`` only then).
    """
    row = {
        "check": name,
        "value": float(value),
        "passed": bool(passed) and assessed,
        "criterion": criterion,
        "stability": stability,
    }
    if not assessed:
        row["assessed"] = False
    return row


def partner_component(network, port: str):
    """``(name, component)`` of the component connected to `port` (``"comp.port"``), or None."""
    for a, b in network.connections:
        if port in (a, b):
            other = b if a == port else a
            name = other.split(".", 1)[0]
            return name, network.components[name]
    return None


class ContactSample(NamedTuple):
    """The contact element at one saved sample (:func:`contact_samples`)."""

    index: int  # sample index in the result
    u: np.ndarray  # the element's stacked port inputs
    signals: dict  # its input signals (the poses), by its own names
    state: object  # its ContactState


def contact_samples(network, name: str, result, indices) -> list[ContactSample]:
    """The contact element `name` at the saved samples `indices` of `result`.

    The element's port inputs come from ``network.port_values``, its pose signals from their
    publishers; each ContactState is evaluated in the sample's own mode.
    """
    from ..system import Context

    comp = network.components[name]
    ports = tuple(f"{name}.{p.name}" for p in comp.ports)
    j = network.switched_components.index(name)
    sources = {}
    for out, inp in network.signal_connections:
        c_in, s_in = inp.split(".")
        if c_in == name:
            c_out, s_out = out.split(".")
            sources[s_in] = (network.components[c_out], network.component_slice(c_out), s_out)
    sl = network.component_slice(name)
    samples = []
    for i in indices:
        t, x, mode = float(result.t[i]), result.x[i], tuple(int(m) for m in result.mode[i])
        pv = network.port_values(t, x, mode, ports)
        u = np.concatenate([pv[p][0] for p in ports])
        sig = {k: np.asarray(pub.signal(s, x[psl], Context(t=t))) for k, (pub, psl, s) in sources.items()}
        state = comp.contact_state(x[sl], u, Context(t=t, mode=mode[j], signals=sig))
        samples.append(ContactSample(int(i), u, sig, state))
    return samples


def task_section(task: str, network, contact: str, result, analysis) -> TaskSection | None:
    """The section of `task` (tapping, rolling), or None for the other tasks."""
    if task == "tapping":
        from .tapping_report import tapping_section

        return tapping_section(network, contact, result, analysis)
    if task == "rolling":
        from .rolling_report import rolling_section

        return rolling_section(network, contact, result, analysis)
    return None


def add_task_section(analysis, network, contact: str, result) -> None:
    """Add the task's section to `analysis` (a TaskAnalysis), with its evidence, if it has one."""
    section = task_section(analysis.task, network, contact, result, analysis)
    if section is None:
        return
    analysis.sections[section.key] = section
    kept = [e for e in analysis.evidence if e["check"] not in section.replaces]
    analysis.evidence = kept + list(section.evidence)
