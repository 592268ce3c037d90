"""Analysis and report of a massage run: forces, energies, coupled-stability evidence.

:func:`analyze` turns a scenario (or any network that contains a
:class:`~phmassage.components.interface.ContactInterface`, found by type) and its
:class:`~phmassage.simulate.SimulationResult` into a :class:`TaskAnalysis` with the per-sample
quantities (contact forces, the wrench a wrist force/torque sensor at the head would read, Δ,
the contact mode) and the summary metrics of ``report.json``. :meth:`TaskAnalysis.write` writes
``report.json`` and ``report.md``.

Coupled stability is judged from evidence, each check with its number (docs/physics.md §3.3,
§3.4, §6; erratum 26): the ledger closes; every element dissipates (P_diss ≥ 0); the robot (arm
and controller) is passive at the interaction port once the setpoint power is accounted for;
the total storage never exceeds its initial value plus the energy injected by the moving
setpoint and any non-passive term; the penetration stays bounded; the solver succeeded.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .plausibility import MIN_SAMPLES
from .sections import add_task_section
from .sections import check as _check

__all__ = ["TaskAnalysis", "analyze", "EVIDENCE_TOLERANCES", "BOOKS_CHECK"]

#: thresholds of the evidence checks (J, W, m, or a fraction)
EVIDENCE_TOLERANCES = {
    "ledger_residual_rel": 1e-6,
    "dissipation_floor_W": -1e-9,
    "passivity_floor_J": -1e-6,
    "penetration_limit_m": 0.06,
    "force_window_N": (10.0, 40.0),
    "positive_force_fraction": 0.95,
}

#: the evidence check that says whether the energy books closed (:attr:`TaskAnalysis.books_close`)
BOOKS_CHECK = "ledger_residual_vs_energy_moved"


@dataclass
class TaskAnalysis:
    """Per-sample quantities and summary metrics of one run."""

    task: str
    scenario: str
    controller: str
    t: np.ndarray
    normal_force: np.ndarray  # f_n ≥ 0, N (force of the tissue on the head along the normal)
    tangential_force: np.ndarray  # |f_t|, N
    sensor_wrench: np.ndarray  # (N, 6): contact wrench on the head in the head frame, at its centre
    delta: np.ndarray  # Δ, m
    in_contact: np.ndarray  # bool
    ledger: object
    ramp_time: float
    wall_time: float
    status: int
    message: str
    metrics: dict = field(default_factory=dict)
    evidence: list = field(default_factory=list)
    sections: dict = field(default_factory=dict)  # task sections by report.json key (tasks/sections.py)
    timing: object = None  # RunTiming of the run (report.json key "timing"; tasks/timing.py), or None

    @property
    def coupled_stable(self) -> bool:
        return all(e["passed"] for e in self.evidence if e.get("stability", True))

    @property
    def books_close(self) -> bool:
        """Whether the energy books closed (the evidence :data:`BOOKS_CHECK`).

        The stability evidence is read from the ledger, so it counts only when they do: a run
        that is not coupled stable *and* whose books did not close is not certified either way
        (the integration was too loose for the evidence; tighten ``sim.rtol``), which is not the
        same as a run whose books close and whose passivity or storage checks fail.
        """
        return all(e["passed"] for e in self.evidence if e["check"] == BOOKS_CHECK)

    def report_dict(self) -> dict:
        out = {
            "task": self.task,
            "scenario": self.scenario,
            "controller": self.controller,
            **self.metrics,
            **{key: section.data for key, section in self.sections.items()},
            "coupled_stable": bool(self.coupled_stable),
            "books_close": bool(self.books_close),
            "evidence": self.evidence,
        }
        if self.timing is not None:
            out["timing"] = self.timing.to_json()
        return _jsonable(out)

    def summary_text(self) -> str:
        m = self.metrics
        lines = [
            f"{self.task} / {self.scenario} / controller {self.controller}: "
            f"{m['duration_s']:.2f} s simulated in {m['wall_time_s']:.2f} s",
            f"  normal force: peak {m['peak_normal_force_N']:.2f} N, "
            f"mean {m['mean_normal_force_N']:.2f} N "
            f"({_window_text(m['metrics_window'])}); "
            f"contact {100 * m['contact_fraction']:.1f} % of the time",
            f"  energy dissipated {m['energy_dissipated_J']:.4f} J; ledger residual max "
            f"{m['ledger_residual_max_J']:.2e} J ({m['ledger_residual_rel']:.2e} of the dissipated)",
            *(section.summary for section in self.sections.values()),
            f"  coupled stable: {'yes' if self.coupled_stable else 'NO'} (from the checks below"
            + ("" if self.books_close else "; the books did not close: tighten `sim.rtol`")
            + ")",
        ]
        deciding, targets = self._split_evidence()
        for e in deciding:
            mark = "ok " if e["passed"] else "FAIL"
            lines.append(f"    [{mark}] {e['check']}: {e['value']:.3e} ({e['criterion']})")
        if targets:
            lines.append("  task targets (informative: they do not decide the verdict):")
            for e in targets:
                mark = _target_mark(e).ljust(7)
                lines.append(f"    [{mark}] {e['check']}: {e['value']:.3e} ({e['criterion']})")
        return "\n".join(lines)

    def _split_evidence(self) -> tuple[list, list]:
        """The checks that decide the verdict, and the informative task targets."""
        deciding = [e for e in self.evidence if e.get("stability", True)]
        return deciding, [e for e in self.evidence if not e.get("stability", True)]

    def markdown(self, figures=None) -> str:
        """``report.md``; `figures`: the names of the figure files beside it (default the three
        of :data:`phmassage.plotting.FIGURE_FILES`; :meth:`write` lists those in its folder)."""
        from ..plotting import FIGURE_FILES

        m = self.metrics
        figures = FIGURE_FILES if figures is None else tuple(figures)
        shown = ", ".join(f"`{name}`" for name in figures) if figures else "none (plots were off)"
        deciding, targets = self._split_evidence()
        rows = "\n".join(
            f"| {e['check']} | {e['value']:.3e} | {e['criterion']} | "
            f"{'pass' if e['passed'] else '**fail**'} |"
            for e in deciding
        )
        target_rows = "\n".join(
            f"| {e['check']} | {e['value']:.3e} | {e['criterion']} | {_target_mark(e)} |" for e in targets
        )
        open_books = (
            ""
            if self.books_close
            else " The books did not close, so the other checks certify nothing either way: tighten\n"
            "`sim.rtol` and run again."
        )
        return f"""# Massage run: {self.task}, {self.scenario}, controller {self.controller}

Simulated {m["duration_s"]:.2f} s in {m["wall_time_s"]:.2f} s of wall time
({m["wall_over_sim"]:.3f} s per simulated second); solver status {self.status} ({self.message}).

## Contact force ({_window_text(m["metrics_window"])})

| quantity | value |
|---|---|
| peak normal force | {m["peak_normal_force_N"]:.2f} N |
| mean normal force | {m["mean_normal_force_N"]:.2f} N |
| minimum normal force | {m["min_normal_force_N"]:.2f} N |
| force ripple (peak to peak) | {m["force_ripple_N"]:.2f} N |
| peak tangential force | {m["peak_tangential_force_N"]:.2f} N |
| time with positive normal force | {100 * m["positive_force_fraction"]:.1f} % |
| contact fraction (whole run) | {100 * m["contact_fraction"]:.1f} % |
| maximum penetration | {1e3 * m["max_penetration_m"]:.2f} mm |
| contact losses after ramp-in | {m["loss_of_contact_count"]} |

## Energy

| quantity | value |
|---|---|
| energy dissipated | {m["energy_dissipated_J"]:.5f} J |
| setpoint work ∫∂H/∂t | {m["setpoint_work_J"]:.5f} J |
| non-passive work | {m["nonpassive_work_J"]:.3e} J |
| ledger residual, max | {m["ledger_residual_max_J"]:.3e} J |
| ledger residual / dissipated | {m["ledger_residual_rel"]:.3e} |

## Coupled stability: {"yes" if self.coupled_stable else "no"}

The verdict is "yes" exactly when every check of this table passes.{open_books}

| check | value | criterion | result |
|---|---|---|---|
{rows}
{"".join(chr(10) + section.markdown for section in self.sections.values())}

## Task targets (informative: they do not decide the verdict)

| target | value | criterion | result |
|---|---|---|---|
{target_rows}

Figures: {shown}. Data: `result.npz`, `result.csv`.
"""

    def write(self, folder) -> list[Path]:
        """Write ``report.json`` and ``report.md`` into `folder`; the report lists the figures
        of :data:`phmassage.plotting.FIGURE_FILES` the folder holds."""
        from ..plotting import FIGURE_FILES

        folder = Path(folder)
        p_json = folder / "report.json"
        p_md = folder / "report.md"
        p_json.write_text(json.dumps(self.report_dict(), indent=2) + "\n")
        p_md.write_text(self.markdown(figures=[n for n in FIGURE_FILES if (folder / n).is_file()]))
        return [p_json, p_md]


def _target_mark(e: dict) -> str:
    """How a task target reads: met, not met, or not assessed (too few samples to judge)."""
    if not e.get("assessed", True):
        return "not assessed"
    return "met" if e["passed"] else "not met"


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


@dataclass(frozen=True)
class _Subject:
    """What :func:`analyze` needs to know about the run besides its samples."""

    network: object
    contact: str  # name of the ContactInterface analysed
    task: str
    scenario: str
    controller: str
    ramp_time: float


def _contact_name(net, contact) -> str:
    from ..components.ball import BallContactInterface
    from ..components.interface import ContactInterface

    kinds = (ContactInterface, BallContactInterface)
    found = [n for n, c in net.components.items() if isinstance(c, kinds)]
    if contact is not None:
        if contact not in found:
            raise ParameterError(
                f"`contact` must name a ContactInterface of the network; got {contact!r} "
                f"(contact interfaces: {', '.join(found) or 'none'})."
            )
        return contact
    if len(found) != 1:
        raise ParameterError(
            "the network must contain exactly one ContactInterface, or name it with `contact`; "
            f"found {len(found)} ({', '.join(found) or 'none'})."
        )
    return found[0]


def _subject(source, result, contact, ramp_time, task, scenario, controller) -> _Subject:
    """The network and the labels: from a Scenario, or from a Network (and the keywords)."""
    is_scenario = hasattr(source, "network") and hasattr(source, "config")
    net = getattr(result, "network", None)
    if net is None:
        net = source.network if is_scenario else source
    if net is None or not hasattr(net, "components"):
        raise ParameterError(
            "`source` must be a Scenario or a Network (the result carries no network); got "
            f"{type(source).__name__}."
        )
    name = _contact_name(net, contact)
    if controller is None:
        variants = [getattr(c, "variant", None) for c in net.components.values()]
        variants = [v for v in variants if isinstance(v, str)]
        controller = source.controller_variant if is_scenario else (variants[0] if variants else "-")
    if ramp_time is None:
        ramp_time = float(source.config["site"].ramp_time) if is_scenario else 0.0
    return _Subject(
        net,
        name,
        task if task is not None else (source.task if is_scenario else "custom"),
        scenario if scenario is not None else (source.name if is_scenario else "network"),
        str(controller),
        float(ramp_time),
    )


def _partner(net, port: str) -> str:
    """The port connected to `port` (``"comp.port"``)."""
    for a, b in net.connections:
        if port in (a, b):
            return b if a == port else a
    raise ParameterError(f"port `{port}` is not connected to another component.")


def _robot(net, contact: str, head_side: str) -> set:
    """Components joined to `head_side` by power connections that avoid the contact (arm, controller)."""
    edges = [(a.rpartition(".")[0], b.rpartition(".")[0]) for a, b in net.connections]
    robot, grew = {head_side}, True
    while grew:
        grew = False
        for a, b in edges:
            if contact in (a, b):
                continue
            if (a in robot) != (b in robot):
                robot |= {a, b}
                grew = True
    return robot


def _contact_samples(sub: _Subject, t, x, modes):
    """Per sample: the wrench on the head W (world), the head pose, Δ and the contact normal."""
    from ..system import Context

    net, name = sub.network, sub.contact
    comp = net.components[name]
    head_port = _partner(net, f"{name}.head")
    W = np.array(
        [net.port_values(t[i], x[i], tuple(modes[i]), (head_port,))[head_port][0] for i in range(len(t))]
    ).reshape(len(t), 6)
    j = net.switched_components.index(name)
    delta = np.array(
        [float(np.atleast_1d(net.switching_functions(t[i], x[i], tuple(modes[i])))[j]) for i in range(len(t))]
    )
    in_contact = modes[:, j] == comp.modes.index("contact")
    sources = {}  # the contact's pose inputs: (publisher, its state slice, signal name)
    for out, inp in net.signal_connections:
        c_in, _, s_in = inp.rpartition(".")
        if c_in == name:
            c_out, _, s_out = out.rpartition(".")
            sources[s_in] = (net.components[c_out], net.component_slice(c_out), s_out)
    normals = np.empty((len(t), 3))
    poses = np.empty((len(t), 4, 4))
    for i in range(len(t)):
        sig = {k: pub.signal(s, x[i][sl], Context(t=float(t[i]))) for k, (pub, sl, s) in sources.items()}
        ctx = Context(t=float(t[i]), mode=int(modes[i, j]), signals=sig)
        normals[i] = comp.geometry(ctx).normal
        poses[i] = np.reshape(sig["head_pose"], (4, 4))
    return W, poses, delta, in_contact, normals


def analyze(
    source,
    result,
    *,
    contact: str | None = None,
    ramp_time: float | None = None,
    task: str | None = None,
    scenario: str | None = None,
    controller: str | None = None,
) -> TaskAnalysis:
    """Per-sample forces, Δ, sensor wrench, metrics and stability evidence of a run.

    Parameters
    ----------
    source : Scenario or Network
        A built scenario (its network, task, name, controller and ramp time), or any network
        that contains a :class:`~phmassage.components.interface.ContactInterface` (found by type;
        the network of `result` is used when it carries one).
    result : SimulationResult
    contact : str, optional
        Name of the contact interface, when the network has several.
    ramp_time : float, optional
        Samples before it are left out of the force metrics, s; default the scenario's
        ``site.ramp_time``, 0 for a network.
    task, scenario, controller : str, optional
        Labels of the report; default the scenario's, or ``"custom"``, ``"network"`` and the
        variant of an impedance controller in the network.

    Raises
    ------
    ParameterError
        When no (or more than one unnamed) ContactInterface is found.

    Notes
    -----
    The wrench on the head is the input of the port connected to the interface's ``head`` port;
    the contact normal comes from the interface's geometry at the poses its publishers send; the
    robot of the passivity evidence is every component joined to that port's owner by power
    connections that do not pass through the interface (the arm and its controller).
    """
    sub = _subject(source, result, contact, ramp_time, task, scenario, controller)
    t = np.asarray(result.t, float)
    x = np.asarray(result.x, float)
    modes = np.asarray(result.mode).reshape(len(t), -1)
    W, poses, delta, in_contact, normals = _contact_samples(sub, t, x, modes)
    sensor = np.empty((len(t), 6))
    for i in range(len(t)):
        R = poses[i][:3, :3]
        sensor[i, :3] = R.T @ W[i, :3]
        sensor[i, 3:] = R.T @ W[i, 3:]
    fn = np.einsum("ij,ij->i", W[:, :3], normals)
    ft = np.linalg.norm(W[:, :3] - fn[:, None] * normals, axis=1)
    metrics = _metrics(t, fn, ft, delta, in_contact, sub.ramp_time, result)
    head_owner = _partner(sub.network, f"{sub.contact}.head").rpartition(".")[0]
    robot = _robot(sub.network, sub.contact, head_owner)
    analysis = TaskAnalysis(
        task=sub.task,
        scenario=sub.scenario,
        controller=sub.controller,
        t=t,
        normal_force=fn,
        tangential_force=ft,
        sensor_wrench=sensor,
        delta=delta,
        in_contact=in_contact,
        ledger=result.ledger,
        ramp_time=sub.ramp_time,
        wall_time=metrics["wall_time_s"],
        status=int(result.status),
        message=str(result.message),
        metrics=metrics,
        evidence=_evidence(result, metrics, robot),
    )
    add_task_section(analysis, sub.network, sub.contact, result)  # tapping, rolling
    return analysis


def _window(t, ramp: float) -> tuple[np.ndarray, dict]:
    """The samples the force statistics cover, and ``report.json["metrics_window"]``.

    The samples at or after the ramp; a run that ends before the ramp has none, and its
    statistics cover the whole run (``after_ramp`` false). ``assessed`` says whether the window
    holds :data:`~phmassage.tasks.plausibility.MIN_SAMPLES` samples, the fewest the force
    targets are judged on.
    """
    after = t >= ramp
    after_ramp = bool(np.any(after))
    if not after_ramp:
        after = np.ones_like(t, dtype=bool)
    n = int(np.count_nonzero(after))
    window = {
        "start_s": float(t[after][0]) if n else 0.0,
        "end_s": float(t[after][-1]) if n else 0.0,
        "n_samples": n,
        "after_ramp": after_ramp,
        "ramp_time_s": float(ramp),
        "assessed": after_ramp and n >= MIN_SAMPLES,
    }
    return after, window


def _window_text(window: dict) -> str:
    """What the force statistics cover, for the summary and report.md."""
    ramp = window["ramp_time_s"]
    if not window["after_ramp"]:
        return f"whole run: it ends before the {ramp:.2f} s ramp"
    n = window["n_samples"]
    if n < MIN_SAMPLES:
        return f"after the {ramp:.2f} s ramp: only {n} sample{'s' if n != 1 else ''}"
    return f"after the {ramp:.2f} s ramp"


def _metrics(t, fn, ft, delta, in_contact, ramp, result) -> dict:
    after, window = _window(t, ramp)
    fa = fn[after]
    led = result.ledger
    duration = float(t[-1] - t[0]) if len(t) else 0.0
    wall = float(getattr(result.stats, "wall_time", float("nan")))
    contact_after = in_contact[after]
    losses = int(np.sum(contact_after[:-1] & ~contact_after[1:])) if contact_after.size > 1 else 0
    time_work = led.total("time")[-1] if len(t) else 0.0
    nonpassive_work = led.total("nonpassive")[-1] if len(t) else 0.0
    return {
        "duration_s": duration,
        "peak_normal_force_N": float(np.max(fa)),
        "mean_normal_force_N": float(np.mean(fa)),
        "min_normal_force_N": float(np.min(fa)),
        "force_ripple_N": float(np.max(fa) - np.min(fa)),
        "peak_tangential_force_N": float(np.max(ft[after])),
        "positive_force_fraction": float(np.mean(fa > 0.0)),
        "contact_fraction": float(np.mean(in_contact)),
        "max_penetration_m": float(max(0.0, -np.min(delta))),
        "loss_of_contact_count": losses,
        "energy_dissipated_J": float(led.energy_dissipated),
        "setpoint_work_J": float(time_work),
        "nonpassive_work_J": float(nonpassive_work),
        "ledger_residual_max_J": float(led.residual_max),
        "ledger_residual_rel": float(led.residual_rel),
        "wall_time_s": wall,
        "wall_over_sim": wall / duration if duration > 0 else float("nan"),
        "rhs_calls": int(getattr(result.stats, "rhs_calls", 0)),
        "n_events": len(result.events),
        "metrics_window": window,
    }


def _evidence(result, metrics, robot) -> list:
    led = result.ledger
    lines = led.line_names
    tol = EVIDENCE_TOLERANCES
    evidence = [
        _check("solver_success", result.status, result.status == 0, "status == 0"),
        _check(
            "ledger_residual_rel",
            led.residual_rel,
            led.residual_rel <= tol["ledger_residual_rel"],
            f"≤ {tol['ledger_residual_rel']:g} of the energy dissipated (task)",
            stability=False,
        ),
        # the books close relative to the energy that moved (with a tank most of the damping
        # power is stored, not dissipated, so the dissipated energy alone is a poor scale)
        _check(
            BOOKS_CHECK,
            led.residual_max / max(led.energy_dissipated, led.energy_moved, 1e-300),
            led.residual_max <= tol["ledger_residual_rel"] * max(led.energy_dissipated, led.energy_moved),
            f"≤ {tol['ledger_residual_rel']:g} of max(dissipated, largest line) (books close)",
        ),
    ]
    # every element dissipates: each cumulative dissipation line is non-decreasing
    worst = 0.0
    for name in lines:
        if name.startswith("dissipated.") or name.startswith("reset."):
            v = led.line(name)
            if v.size > 1:
                worst = min(worst, float(np.min(np.diff(v))))
    evidence.append(
        _check("min_dissipation_step_J", worst, worst >= tol["dissipation_floor_W"], "≥ -1e-9 J (P_diss ≥ 0)")
    )
    # passivity of the robot (arm + controller) at the interaction port: with the books closed,
    # ∫P_int + ∫∂H_c/∂t − ΔH_c = ∫P_diss,robot − ∫P_nonpassive,robot, so the margin is the
    # robot's cumulative dissipation less its non-passive work (negative for a non-passive
    # controller such as variant C when P_C > 0 wins, or a torque-derivative term)
    margin = np.zeros_like(led.t)
    for name in lines:
        kind, _, comp = name.partition(".")
        if comp in robot:
            if kind in ("dissipated", "reset"):
                margin = margin + led.line(name)
            elif kind == "nonpassive":
                margin = margin - led.line(name)
    margin_min = float(np.min(margin)) if margin.size else 0.0
    evidence.append(
        _check(
            "robot_passivity_margin_J",
            margin_min,
            margin_min >= tol["passivity_floor_J"],
            "minimum over t ≥ -1e-6 J: ΔH_c ≤ ∫P_interaction + ∫∂H_c/∂t",
        )
    )
    # storage bound: H(t) − H(0) ≤ ∫∂H/∂t + ∫P_nonpassive + ∫P_supplied (the network is passive)
    H = sum(v - v[0] for v in led.storage.values()) if led.storage else np.zeros_like(led.t)
    bound = led.total("time") + led.total("nonpassive") + led.total("supplied")
    # over t > t0 (at t0 the difference is zero by construction); negative = energy dissipated
    excess = float(np.max((H - bound)[1:])) if np.size(H) > 1 else 0.0
    scale = max(1.0, float(np.max(np.abs(bound))) if np.size(bound) else 1.0)
    evidence.append(
        _check(
            "storage_excess_J",
            excess,
            excess <= 1e-6 * scale + led.residual_max,
            "≤ ledger residual: H(t) − H(0) ≤ injected energy",
        )
    )
    pen = metrics["max_penetration_m"]
    evidence.append(
        _check(
            "max_penetration_m", pen, pen < tol["penetration_limit_m"], f"< {tol['penetration_limit_m']} m"
        )
    )
    # the force targets are statistics of the post-ramp samples: not judged on fewer than
    # MIN_SAMPLES of them (a run that ends at or before the ramp)
    lo, hi = tol["force_window_N"]
    assessed = metrics["metrics_window"]["assessed"]
    evidence.append(
        _check(
            "positive_force_fraction",
            metrics["positive_force_fraction"],
            metrics["positive_force_fraction"] >= tol["positive_force_fraction"],
            "≥ 0.95 after ramp-in (task)",
            stability=False,
            assessed=assessed,
        )
    )
    evidence.append(
        _check(
            "peak_normal_force_N",
            metrics["peak_normal_force_N"],
            lo <= metrics["peak_normal_force_N"] <= hi,
            f"in [{lo:g}, {hi:g}] N (task)",
            stability=False,
            assessed=assessed,
        )
    )
    return evidence
