"""Plausibility rules of a scenario configuration: settings that cannot give a meaningful run.

:func:`check_plausibility` reads a scenario's configuration
(:func:`~phmassage.tasks.scenarios.scenario_config` with the overrides applied) and returns one
:class:`Finding` per broken rule, each naming the dotted parameters that break it and saying why;
:func:`enforce` turns them into an exception or warnings.
:func:`~phmassage.tasks.scenarios.build_scenario` does both before it builds anything.

Three severities:

``"error"`` (:class:`~phmassage.errors.ParameterError`, always)
    The run's answer would be wrong, or could not be computed:

    * a number beyond :data:`MAX_MAGNITUDE` in any parameter (no quantity of the model is that
      large in SI units, and its squares overflow), a commanded indentation deeper than
      :data:`MAX_DEPTH`;
    * fewer than :data:`MIN_SAMPLES` saved samples in the run (``sim.duration / sim.save_dt``):
      the report's contact fraction, mean and peak force are statistics of the saved samples;
    * fewer than :data:`MIN_PER_PERIOD` saved samples, solver steps (``sim.max_step``) or joint
      reference samples (``site.reference_rate``, joint controllers) per period of the motion
      (``motion.frequency``): Nyquist's two per period with a margin of 2. Beyond it the motion
      aliases: the solver or the sampling steps over it, and the report describes another motion.

``"limit"`` (:class:`~phmassage.errors.ParameterError`; a warning with ``sim.allow_implausible``)
    Possible, but almost surely a typo: more than :data:`MAX_STEPS` solver steps at
    ``sim.max_step`` (hours of computing), a saved trajectory above :data:`MAX_SAVED_BYTES`
    (``sim.duration / sim.save_dt`` samples of the state and the ledger lines), more than
    :data:`MAX_REFERENCE_SAMPLES` inverse-kinematics solves for the joint reference.

``"warning"`` (:class:`~phmassage.errors.PHMassageWarning`; silent with ``sim.allow_implausible``)
    A value outside the physical range of :data:`RANGES` (wide: about ten times the spread of
    published values), between :data:`MIN_PER_PERIOD` and :data:`GOOD_PER_PERIOD` samples per
    motion period (the peak force read up to 5 % low), or fewer than :data:`MIN_SAMPLES` saved
    samples after the ramp (``site.ramp_time``): the report's force statistics then cover those
    few (or the whole run, if it ends before the ramp) and it does not assess the force targets.
    A researcher may mean it (a short test run).

``sim.allow_implausible=true`` (command line: ``--allow-implausible``) is the flag: the warnings
are silenced and the limits become warnings; the errors stay.

Examples
--------
>>> from phmassage.tasks.config import apply_overrides
>>> from phmassage.tasks.scenarios import scenario_config
>>> config = apply_overrides(scenario_config("lying", "pressing"), {"sim.save_dt": 10.0})
>>> [f.parameters for f in check_plausibility(config)]
[('sim.save_dt', 'sim.duration'), ('motion.frequency', 'sim.save_dt')]
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, PHMassageWarning

__all__ = [
    "Finding",
    "PlausibleRange",
    "RANGES",
    "MIN_SAMPLES",
    "MIN_PER_PERIOD",
    "GOOD_PER_PERIOD",
    "MAX_STEPS",
    "MAX_SAVED_BYTES",
    "MAX_REFERENCE_SAMPLES",
    "MAX_MAGNITUDE",
    "MAX_DEPTH",
    "check_plausibility",
    "enforce",
]

#: fewest saved samples in a run (the report's statistics are over the samples)
MIN_SAMPLES = 20
#: fewest samples, steps or reference samples per motion period: Nyquist's 2, margin 2
MIN_PER_PERIOD = 4
#: below this many samples per period, a warning (a sampled cosine peak reads cos(π/10) ≈ 0.95)
GOOD_PER_PERIOD = 10
#: most solver steps (duration / max_step) before the run is called implausible
MAX_STEPS = 1e8
#: largest saved trajectory, bytes (4 GiB)
MAX_SAVED_BYTES = 4 * 2**30
#: most inverse-kinematics solves of the joint reference (duration × reference_rate)
MAX_REFERENCE_SAMPLES = 1e7
#: largest magnitude of any parameter, SI units (beyond it, squares and fourth powers overflow)
MAX_MAGNITUDE = 1e30
#: deepest commanded indentation, m (a body is not thicker)
MAX_DEPTH = 0.5


@dataclass(frozen=True)
class Finding:
    """One broken rule: the dotted parameters that break it, the severity, a one-line message."""

    parameters: tuple[str, ...]
    severity: str  # "error", "limit" or "warning"
    message: str


@dataclass(frozen=True)
class PlausibleRange:
    """The physical range of a parameter (every entry of a vector) and where it comes from."""

    name: str  # dotted parameter
    low: float
    high: float
    unit: str
    reason: str


#: physical ranges (warnings outside); about ten times the spread of published values
RANGES: tuple[PlausibleRange, ...] = (
    PlausibleRange(
        "human.mass", 0.5, 150.0, "kg", "effective mass of a body part: forearm ~1.5 kg, seated body 50 kg"
    ),
    PlausibleRange(
        "human.stiffness", 1e2, 1e6, "N/m", "body support: 5e3 (relaxed) to 4e4 N/m (seated, vertical)"
    ),
    PlausibleRange("arm.stiffness", 5.0, 1e5, "N·m/rad", "compliant joints 100–1000, harmonic drives ~1e4"),
    PlausibleRange(
        "arm.rotor_inertia", 1e-4, 10.0, "kg·m²", "reflected rotor inertia N²J_rotor ~0.01–1 kg·m²"
    ),
    PlausibleRange("arm.head_radius", 2e-3, 0.2, "m", "massage heads are 20–40 mm"),
    PlausibleRange(
        "tissue.exponent", 1.0, 3.0, "", "Hunt–Crossley exponents 1 (linear) to 2.5; 3/2 for Hertz"
    ),
    PlausibleRange(
        "controller.stiffness", 0.5, 1e5, "N·m/rad", "joint impedance gains of the order of the joints' K"
    ),
    PlausibleRange(
        "controller.damping", 0.0, 1e4, "N·m·s/rad", "damping ratios 0.5–0.7 at gains ~100 N·m/rad"
    ),
    PlausibleRange("controller.inertia_ratio", 1.0, 100.0, "", "B/B_θ of 3 to 10 in practice"),
    PlausibleRange("controller.cartesian_stiffness", 1.0, 1e5, "N/m", "Cartesian impedances 100–5000 N/m"),
    PlausibleRange("controller.cartesian_damping", 0.0, 1e4, "N·s/m", "damping ratios 0.5–1"),
    PlausibleRange("site.target_force", 0.5, 200.0, "N", "massage forces 10–40 N; 200 N hurts"),
    PlausibleRange("motion.frequency", 0.0, 10.0, "Hz", "hand massage 0.3–2.7 Hz"),
    PlausibleRange("friction.friction_coefficient", 0.0, 2.0, "", "skin: 0.05 (oiled) to 0.6 (cloth)"),
)

# tissue stiffness is stated as the force at 10 mm indentation, k·(0.01 m)ⁿ, whatever the exponent
_TISSUE_FORCE_10MM = (0.1, 200.0)  # N; soft tissue under a 20 mm head: 3.5–7.5 N (Hertz, E = 15–30 kPa)
_TISSUE_ALPHA = 50.0  # s/m: α = λ/k of soft tissue is 1–5 s/m
_DEPTH = 0.08  # m: commanded indentation beyond which the head reaches bone in most sites


def _motion_depth(motion) -> float:
    """Deepest commanded indentation: preload plus amplitude, or a tapping stroke's hold depth."""
    return float(
        getattr(motion, "preload", 0.0) + getattr(motion, "amplitude", 0.0) + getattr(motion, "depth", 0.0)
    )


def _motion_rate(motion) -> tuple[str, float]:
    """The motion's repetition rate, Hz, and its parameter: ``motion.frequency`` (``motion.rate`` for
    tapping)."""
    name = "frequency" if hasattr(motion, "frequency") else "rate"
    return f"motion.{name}", float(getattr(motion, name))


def _depth_finding(motion, severity: str, limit: str) -> Finding:
    """The commanded indentation (preload, plus the amplitude of a motion that has one) beyond `limit`."""
    names = tuple(f"motion.{n}" for n in ("preload", "amplitude", "depth") if hasattr(motion, n))
    return Finding(
        names,
        severity,
        f"the commanded indentation {' + '.join(f'`{n}`' for n in names)} = "
        f"{_motion_depth(motion):g} m is deeper than {limit}.",
    )


def _sampling(config, controller: str, out: list[Finding]) -> None:
    sim, motion, site = config["sim"], config["motion"], config["site"]
    duration, save_dt, max_step = float(sim.duration), float(sim.save_dt), float(sim.max_step)
    rate_name, f = _motion_rate(motion)
    n_samples = duration / save_dt
    if n_samples < MIN_SAMPLES:
        out.append(
            Finding(
                ("sim.save_dt", "sim.duration"),
                "error",
                f"`sim.save_dt` = {save_dt:g} s leaves {math.floor(n_samples) + 1} saved samples in "
                f"`sim.duration` = {duration:g} s; the report's statistics (contact fraction, mean and "
                f"peak force) need at least {MIN_SAMPLES}: use `sim.save_dt` ≤ "
                f"{duration / MIN_SAMPLES:.3g} s.",
            )
        )
    ramp = float(site.ramp_time)
    n_after = math.floor((duration - ramp) / save_dt + 1e-9) + 1 if duration >= ramp else 0
    if n_samples >= MIN_SAMPLES and n_after < MIN_SAMPLES:
        out.append(
            Finding(
                ("sim.duration", "site.ramp_time"),
                "warning",
                f"`sim.duration` = {duration:g} s leaves {n_after} saved sample{'' if n_after == 1 else 's'} "
                f"after the `site.ramp_time` = {ramp:g} s ramp (every `sim.save_dt` = {save_dt:g} s), "
                f"fewer than the {MIN_SAMPLES} the force statistics need: they cover "
                + ("the whole run" if n_after == 0 else "only those")
                + " and the report does not assess the force targets; use `sim.duration` ≥ "
                f"{ramp + (MIN_SAMPLES - 1) * save_dt:.3g} s.",
            )
        )
    # (parameter, its interval in s, what it samples, how it reads, the fix at GOOD_PER_PERIOD)
    good = GOOD_PER_PERIOD * f
    intervals = [
        ("sim.save_dt", save_dt, "saved samples", f"{save_dt:g} s", f"`sim.save_dt` ≤ {1 / good:.3g} s"),
        ("sim.max_step", max_step, "solver steps", f"{max_step:g} s", f"`sim.max_step` ≤ {1 / good:.3g} s"),
    ]
    if controller != "cartesian":
        rate = float(site.reference_rate)
        intervals.append(
            (
                "site.reference_rate",
                1.0 / rate,
                "joint reference samples",
                f"{rate:g} Hz",
                f"`site.reference_rate` ≥ {good:.3g} Hz",
            )
        )
    for name, interval, what, shown, fix in intervals:
        per_period = 1.0 / (f * interval)
        if per_period >= GOOD_PER_PERIOD:
            continue
        severity = "error" if per_period < MIN_PER_PERIOD else "warning"
        why = (
            f"below the {MIN_PER_PERIOD} of Nyquist with a margin of 2: the motion aliases and the report "
            "describes another one"
            if severity == "error"
            else f"below {GOOD_PER_PERIOD}: peaks read up to 5 % low"
        )
        out.append(
            Finding(
                (rate_name, name),
                severity,
                f"`{rate_name}` = {f:g} Hz with `{name}` = {shown} gives {per_period:.3g} {what} per "
                f"cycle, {why}; use {fix} or a lower frequency.",
            )
        )
    steps = duration / max_step
    if steps > MAX_STEPS:
        out.append(
            Finding(
                ("sim.max_step", "sim.duration"),
                "limit",
                f"`sim.max_step` = {max_step:g} s over `sim.duration` = {duration:g} s needs at least "
                f"{steps:.2g} solver steps (more than {MAX_STEPS:.0e}: hours of computing); raise "
                f"`sim.max_step` or shorten the run.",
            )
        )
    n_floats = 4 * np.size(config["arm"].stiffness) + 48  # state and ledger lines, about
    saved = (n_samples + 1) * n_floats * 8
    if saved > MAX_SAVED_BYTES:
        out.append(
            Finding(
                ("sim.duration", "sim.save_dt"),
                "limit",
                f"`sim.duration` = {duration:g} s saved every `sim.save_dt` = {save_dt:g} s is "
                f"{n_samples:.3g} samples, about {_bytes(saved)} (limit {_bytes(MAX_SAVED_BYTES)}); "
                f"raise `sim.save_dt` or shorten the run.",
            )
        )
    n_ref = duration * float(site.reference_rate)
    if controller != "cartesian" and n_ref > MAX_REFERENCE_SAMPLES:
        out.append(
            Finding(
                ("sim.duration", "site.reference_rate"),
                "limit",
                f"`sim.duration` = {duration:g} s at `site.reference_rate` = {site.reference_rate:g} Hz "
                f"is {n_ref:.3g} inverse-kinematics solves for the joint reference (limit "
                f"{MAX_REFERENCE_SAMPLES:.0e}); lower the rate or shorten the run.",
            )
        )


def _bytes(n: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.3g} B"


def _magnitudes(config, out: list[Finding]) -> None:
    """Numbers no quantity of the model takes, and depths no body has: refused (their powers overflow)."""
    for section, record in config.items():
        for field, value in vars(record).items():
            if field.startswith("_") or value is None or isinstance(value, bool | str):
                continue
            try:
                arr = np.abs(np.asarray(value, dtype=float))
            except (TypeError, ValueError):
                continue  # a surface object
            if arr.size and float(np.max(arr)) > MAX_MAGNITUDE:
                out.append(
                    Finding(
                        (f"{section}.{field}",),
                        "error",
                        f"`{section}.{field}` = {float(np.max(arr)):g} is beyond any value a quantity of "
                        f"this model takes (|value| ≤ {MAX_MAGNITUDE:g} in SI units): its powers would "
                        "overflow.",
                    )
                )
    motion = config.get("motion")
    if motion is not None and _motion_depth(motion) > MAX_DEPTH:
        out.append(_depth_finding(motion, "error", f"a body is thick ({MAX_DEPTH:g} m)"))


def _ranges(config, out: list[Finding]) -> None:
    for r in RANGES:
        section, field = r.name.split(".", 1)
        record = config.get(section)
        if record is None or not hasattr(record, field):
            continue
        values = np.atleast_1d(np.asarray(getattr(record, field), dtype=float))
        bad = values[(values < r.low) | (values > r.high)]
        if bad.size:
            shown = f"{bad[0]:g}" if values.size == 1 else f"{[float(v) for v in values]}"
            unit = f" {r.unit}" if r.unit else ""
            out.append(
                Finding(
                    (r.name,),
                    "warning",
                    f"`{r.name}` = {shown}{unit} is outside the physical range [{r.low:g}, {r.high:g}]{unit} "
                    f"({r.reason}).",
                )
            )
    tissue = config.get("tissue")
    if tissue is not None and hasattr(tissue, "exponent"):
        f10 = float(tissue.stiffness) * 0.01 ** float(tissue.exponent)
        lo, hi = _TISSUE_FORCE_10MM
        if not lo <= f10 <= hi:
            out.append(
                Finding(
                    ("tissue.stiffness", "tissue.exponent"),
                    "warning",
                    f"`tissue.stiffness` = {tissue.stiffness:g} N/m^{tissue.exponent:g} gives {f10:.3g} N at "
                    f"10 mm indentation, outside the physical range [{lo:g}, {hi:g}] N (soft tissue under a "
                    f"20 mm head: 3.5–7.5 N).",
                )
            )
        alpha = float(tissue.damping) / float(tissue.stiffness)
        if alpha > _TISSUE_ALPHA:
            out.append(
                Finding(
                    ("tissue.damping",),
                    "warning",
                    f"`tissue.damping` = {tissue.damping:g} gives α = λ/k = {alpha:.3g} s/m, above the "
                    f"physical {_TISSUE_ALPHA:g} s/m (soft tissue: 1–5 s/m).",
                )
            )
    motion = config.get("motion")
    if motion is not None and _DEPTH < _motion_depth(motion) <= MAX_DEPTH:
        limit = f"{_DEPTH:g} m (soft tissue over bone is a few centimetres thick)"
        out.append(_depth_finding(motion, "warning", limit))


def check_plausibility(config: Mapping[str, object], controller: str = "A") -> list[Finding]:
    """The broken plausibility rules of a scenario configuration (module docstring), errors first.

    Parameters
    ----------
    config : mapping
        Section name → parameter record, as :func:`~phmassage.tasks.scenarios.scenario_config`.
    controller : {"A", "B", "C", "cartesian"}
        The joint variants follow an inverse-kinematics reference sampled at ``site.reference_rate``.
    """
    out: list[Finding] = []
    _magnitudes(config, out)
    _sampling(config, controller, out)
    _ranges(config, out)
    order = {"error": 0, "limit": 1, "warning": 2}
    return sorted(out, key=lambda f: order[f.severity])


def enforce(findings, *, allow_implausible: bool = False, stacklevel: int = 2) -> None:
    """Raise the errors (and limits) of `findings` as one :class:`ParameterError`; warn the rest.

    With `allow_implausible`, limits are warnings and warnings are silent.

    Raises
    ------
    ParameterError
        One line: the first refused finding's message, with the number of others.
    """
    refused = [
        f for f in findings if f.severity == "error" or (f.severity == "limit" and not allow_implausible)
    ]
    if refused:
        first = refused[0].message
        names = dict.fromkeys(n for f in refused[1:] for n in f.parameters if f"`{n}`" not in first)
        others = ", ".join(f"`{n}`" for n in names)
        more = f" (also refused: {others})" if others else ""
        hint = " Set `sim.allow_implausible=true` to run it anyway." if refused[0].severity == "limit" else ""
        raise ParameterError(refused[0].message + hint + more)
    for f in findings:
        if f.severity == "limit" or (f.severity == "warning" and not allow_implausible):
            hint = "" if f.severity == "limit" else " (silence with `sim.allow_implausible=true`)"
            warnings.warn(f.message + hint, PHMassageWarning, stacklevel=stacklevel + 1)
