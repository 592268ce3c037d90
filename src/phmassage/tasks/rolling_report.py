"""The rolling figures of a rolling run (docs/physics.md §11, "Rolling head").

At every saved sample in contact after the ramp-in, from the ball's
:class:`~phmassage.components.interface.ContactState` (evaluated with the ball's twist):

* **slip speed** ``|v_s|``: the tangential speed of the ball's material point at the contact
  relative to the human's (``|(ξ_x, ξ_y)|``);
* **rolling speed** ``|v_t|``: the tangential speed of the ball centre relative to the human's
  material point at the contact (for a plane, the speed of the contact point over the surface);
* **spin** ``|ω_t|``: the tangential part of the ball's angular velocity relative to the human,
  against the rolling kinematics ``|v_t|/(r_b − δ)`` (δ the indentation: the lever from the
  centre to the contact point is ``r_b − δ``);
* the bearing's dissipation ``D_b|ω_b − ω_t|²`` and the normal force.

Summaries: the **slip ratio** = distance slipped / distance rolled (``∫|v_s| dt / ∫|v_t| dt``),
the **spin ratio** ``∫|ω_t| dt / ∫|v_t|/(r_b − δ) dt`` and the largest spin error, the **rolling
resistance** = energy the contact element dissipated while rolling (``dissipated.<contact>``
from the ledger: bearing, Hunt–Crossley under the moving contact, slider) per metre rolled, and
the normal force.  The ideal model adds its constraint energy (the ``supplied`` line of its
constraint port, which must stay at solver level: ≤ 1e-9 of the rolling dissipation) and the
energy its projections removed at makes (``reset.constraint``).
"""

from __future__ import annotations

import numpy as np

from .sections import TaskSection, check, contact_samples

__all__ = ["rolling_figures", "rolling_section", "SLIP_LIMIT", "CONSTRAINT_LIMIT"]

#: the acceptance of a rolling run: slip ratio (distance slipped / rolled)
SLIP_LIMIT = 0.05
#: the ideal model's constraint energy relative to the rolling dissipation
CONSTRAINT_LIMIT = 1e-9


def _series(network, contact: str, result, analysis) -> dict:
    """Per-sample rolling quantities over the samples in contact after the ramp-in."""
    comp = network.components[contact]
    idx = np.flatnonzero(analysis.in_contact & (analysis.t >= analysis.ramp_time))
    sl = network.component_slice(contact)
    r_b, D_b = comp.ball.radius, comp.ball.bearing_damping
    out = {k: np.empty(idx.size) for k in ("slip", "roll", "spin", "kinematic", "bearing")}
    for k, smp in enumerate(contact_samples(network, contact, result, idx)):
        st = smp.state
        V_tool, V_hum = smp.u[0:6], smp.u[6:12]
        n, pc = st.frame[:3, 2], st.frame[:3, 3]
        origin = np.reshape(smp.signals["surface_pose"], (4, 4))[:3, 3]
        v_rel = V_tool[:3] - (V_hum[:3] + np.cross(V_hum[3:], pc - origin))  # centre vs human at p_c
        v_t = v_rel - (v_rel @ n) * n
        omega = comp.spin(result.x[smp.index][sl])
        w_rel = omega - V_hum[3:]
        w_t = w_rel - (w_rel @ n) * n
        out["slip"][k] = float(np.hypot(st.xi[0], st.xi[1]))
        out["roll"][k] = float(np.linalg.norm(v_t))
        out["spin"][k] = float(np.linalg.norm(w_t))
        lever = r_b - st.d
        out["kinematic"][k] = out["roll"][k] / lever if lever > 0.0 else float("nan")
        dw = omega - V_tool[3:]
        out["bearing"][k] = D_b * float(dw @ dw)
    out["t"] = np.asarray(result.t)[idx]
    out["index"] = idx
    out["normal_force"] = np.asarray(analysis.normal_force)[idx]
    return out


def _integral(y, t) -> float:
    return float(np.trapezoid(y, t)) if y.size > 1 else 0.0


def rolling_figures(network, contact: str, result, analysis) -> dict:
    """The ``rolling`` figures of a run (module docstring) and the per-sample series (``series``)."""
    s = _series(network, contact, result, analysis)
    t = s["t"]
    # integrate over contiguous runs of contact samples only (a break leaves a gap)
    gaps = np.r_[False, np.diff(s["index"]) > 1] if t.size else np.zeros(0, bool)
    pieces = np.split(np.arange(t.size), np.flatnonzero(gaps))

    def integral(y):
        return sum(_integral(y[p], t[p]) for p in pieces if p.size > 1)

    distance = integral(s["roll"])
    slipped = integral(s["slip"])
    kin = np.where(np.isfinite(s["kinematic"]), s["kinematic"], 0.0)
    spin_int, kin_int = integral(s["spin"]), integral(kin)
    led = result.ledger
    dissipated = led.line(f"dissipated.{contact}")
    i0, i1 = (int(s["index"][0]), int(s["index"][-1])) if t.size else (0, 0)
    rolling_dissipation = float(dissipated[i1] - dissipated[i0])
    comp = network.components[contact]
    fn = s["normal_force"]
    out = {
        "model": comp.ball.rolling,
        "ball_radius_m": comp.ball.radius,
        "bearing_damping_N_m_s": comp.ball.bearing_damping,
        "distance_rolled_m": distance,
        "distance_slipped_m": slipped,
        "slip_ratio": slipped / distance if distance > 0.0 else float("nan"),
        "max_slip_speed_m_s": float(np.max(s["slip"])) if t.size else 0.0,
        "max_rolling_speed_m_s": float(np.max(s["roll"])) if t.size else 0.0,
        "spin_ratio": spin_int / kin_int if kin_int > 0.0 else float("nan"),
        "max_spin_error_rad_s": float(np.max(np.abs(s["spin"] - kin))) if t.size else 0.0,
        "max_spin_rad_s": float(np.max(s["spin"])) if t.size else 0.0,
        "rolling_dissipation_J": rolling_dissipation,
        "bearing_dissipation_J": integral(s["bearing"]),
        "rolling_resistance_J_per_m": rolling_dissipation / distance if distance > 0.0 else float("nan"),
        "normal_force_mean_N": float(np.mean(fn)) if t.size else 0.0,
        "normal_force_min_N": float(np.min(fn)) if t.size else 0.0,
        "normal_force_max_N": float(np.max(fn)) if t.size else 0.0,
    }
    if comp.is_ideal:
        line = f"supplied.{contact}.constraint"
        energy = float(led.line(line)[-1]) if line in led.line_names else 0.0
        peak = float(np.max(np.abs(led.line(line)))) if line in led.line_names else 0.0
        out["constraint_energy_J"] = energy
        out["constraint_energy_max_J"] = peak
        out["constraint_energy_rel"] = peak / rolling_dissipation if rolling_dissipation > 0 else float("nan")
        proj = "reset.constraint"
        out["projection_energy_J"] = float(led.line(proj)[-1]) if proj in led.line_names else 0.0
    out["series"] = s
    return out


def rolling_section(network, contact: str, result, analysis) -> TaskSection:
    """The ``rolling`` section of a rolling run's report (module docstring)."""
    fig = rolling_figures(network, contact, result, analysis)
    fig.pop("series")
    evidence = [
        check(
            "slip_ratio",
            fig["slip_ratio"],
            fig["slip_ratio"] <= SLIP_LIMIT,
            f"≤ {SLIP_LIMIT:g}: distance slipped / distance rolled (rolling)",
            stability=False,
        )
    ]
    lines = [
        "## Rolling",
        "",
        f"Ball r_b = {1e3 * fig['ball_radius_m']:.0f} mm, bearing damping "
        f"{fig['bearing_damping_N_m_s']:.2g} N·m·s, {fig['model']} rolling model.",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| distance rolled | {1e3 * fig['distance_rolled_m']:.1f} mm |",
        f"| slip ratio (slipped / rolled) | {fig['slip_ratio']:.3e} |",
        f"| largest slip speed | {fig['max_slip_speed_m_s']:.3e} m/s |",
        f"| spin / (v_t/(r_b − δ)) | {fig['spin_ratio']:.4f} |",
        f"| largest spin error | {fig['max_spin_error_rad_s']:.3e} rad/s "
        f"(spin up to {fig['max_spin_rad_s']:.2f}) |",
        f"| rolling resistance | {fig['rolling_resistance_J_per_m']:.4f} J/m |",
        f"| dissipated while rolling (bearing) | {fig['rolling_dissipation_J']:.5f} J "
        f"({fig['bearing_dissipation_J']:.5f} J) |",
        f"| normal force mean (min, max) | {fig['normal_force_mean_N']:.2f} N "
        f"({fig['normal_force_min_N']:.2f}, {fig['normal_force_max_N']:.2f}) |",
    ]
    if "constraint_energy_J" in fig:
        rel = fig["constraint_energy_rel"]
        lines += [
            f"| constraint energy (largest) | {fig['constraint_energy_max_J']:.3e} J "
            f"({rel:.2e} of the rolling dissipation) |",
            f"| removed by the projections at makes | {fig['projection_energy_J']:.3e} J |",
        ]
        evidence.append(
            check(
                "constraint_energy_rel",
                rel,
                rel <= CONSTRAINT_LIMIT,
                f"≤ {CONSTRAINT_LIMIT:g} of the rolling dissipation (ideal constraint)",
                stability=False,
            )
        )
    summary = (
        f"  rolling ({fig['model']}): slip ratio {fig['slip_ratio']:.2e}, "
        f"spin ratio {fig['spin_ratio']:.4f}, rolling resistance "
        f"{fig['rolling_resistance_J_per_m']:.4f} J/m over {1e3 * fig['distance_rolled_m']:.0f} mm"
    )
    return TaskSection("rolling", fig, "\n".join(lines) + "\n", summary, evidence, ())
