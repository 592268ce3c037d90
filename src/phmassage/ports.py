"""Power ports and signal ports (docs/conventions.md, "Port-Hamiltonian signs" and "Joining ports").

A *power port* carries a conjugate pair (effort e, flow f) of equal dimension whose pairing
``eᵀf`` is the power flowing **into** the component that owns the port (docs/physics.md §1: a
mechanical port is (W, V), W the wrench applied on the body, V its twist).

Each power port has a fixed *causality*: the component either receives the effort and returns
the flow (``"flow_out"``, e.g. an arm's tool port: wrench in, twist out) or receives the flow and
returns the effort (``"effort_out"``, e.g. a tissue contact: twist in, wrench out).  Two ports
can be connected when their causalities are complementary and dimensions and kinds agree; the
connection is the power-conserving junction ``f_a = f_b``, ``e_a = −e_b``.

A *signal port* carries information without power (a pose, the joint state for a controller).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from .errors import PortError

__all__ = ["PortKind", "PowerPort", "SignalPort", "split_full_name", "FLOW_OUT", "EFFORT_OUT"]

FLOW_OUT = "flow_out"
EFFORT_OUT = "effort_out"


class PortKind(Enum):
    """Physical kind of a power port, with the names of its effort and flow."""

    GENERIC = ("effort", "flow")
    JOINT = ("torque", "velocity")  # N·m, rad/s (link side)
    SPATIAL = ("wrench", "twist")  # (f, τ), (v, ω), 6-D, in a stated frame
    CONTACT = ("wrench", "twist")  # (f_x, f_y, f_z, τ_z), (v_x, v_y, v_z, ω_z) in the contact frame
    TRANSLATIONAL = ("force", "velocity")  # N, m/s
    ROTATIONAL = ("torque", "angular_velocity")

    @property
    def effort_name(self) -> str:
        return self.value[0]

    @property
    def flow_name(self) -> str:
        return self.value[1]


@dataclass(frozen=True)
class PowerPort:
    """A power port of a component.

    Parameters
    ----------
    name : str
        Port name, unique within its component ("tool", "motor", "surface").
    dim : int
        Dimension of the effort and of the flow.
    causality : {"flow_out", "effort_out"}
        What the component computes: ``"flow_out"`` takes the effort as input and returns the
        flow; ``"effort_out"`` takes the flow and returns the effort.
    kind : PortKind
        Physical kind; connected ports must have the same kind (GENERIC matches any).  Anything
        but a PortKind (a string such as ``"translational"`` too) is refused with PortError.
    frame : str or None
        Frame the effort and flow are resolved in ("world", "contact", "joint"), for docs.
    """

    name: str
    dim: int
    causality: str = FLOW_OUT
    kind: PortKind = PortKind.GENERIC
    frame: str | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "." in self.name:
            raise PortError(f"`name` must be a non-empty string without '.'; got {self.name!r}.")
        if not isinstance(self.dim, int) or self.dim <= 0:
            raise PortError(f"`dim` of port `{self.name}` must be a positive integer; got {self.dim!r}.")
        if self.causality not in (FLOW_OUT, EFFORT_OUT):
            raise PortError(
                f"`causality` of port `{self.name}` must be 'flow_out' or 'effort_out'; "
                f"got {self.causality!r}."
            )
        if not isinstance(self.kind, PortKind):
            match = str(self.kind).upper() if isinstance(self.kind, str) else None
            hint = f"; did you mean PortKind.{match}?" if match in PortKind.__members__ else "."
            raise PortError(
                f"`kind` of port `{self.name}` must be a PortKind ("
                f"{', '.join(f'PortKind.{k}' for k in PortKind.__members__)}); got {self.kind!r}{hint}"
            )
        if self.frame is not None and not isinstance(self.frame, str):
            raise PortError(f"`frame` of port `{self.name}` must be a string or None; got {self.frame!r}.")

    @property
    def input_name(self) -> str:
        """Name of the input variable ("wrench" for a flow_out spatial port)."""
        return self.kind.effort_name if self.causality == FLOW_OUT else self.kind.flow_name

    @property
    def output_name(self) -> str:
        return self.kind.flow_name if self.causality == FLOW_OUT else self.kind.effort_name

    def describe(self) -> str:
        return (
            f"{self.name} ({self.kind.name.lower()}, dim {self.dim}, in: {self.input_name}, "
            f"out: {self.output_name}{', frame ' + self.frame if self.frame else ''})"
        )


@dataclass(frozen=True)
class SignalPort:
    """A power-less signal: a component's function of its own state, read by another component.

    Parameters
    ----------
    name : str
        Signal name ("joint_state", "head_pose").
    size : int
        Number of floats (a 4x4 pose is 16, row-major).
    description : str
        What the entries are, with units.
    """

    name: str
    size: int
    description: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "." in self.name:
            raise PortError(f"signal `name` must be a non-empty string without '.'; got {self.name!r}.")
        if not isinstance(self.size, int) or self.size <= 0:
            raise PortError(f"`size` of signal `{self.name}` must be a positive integer; got {self.size!r}.")


def split_full_name(full_name: str) -> tuple[str, str]:
    """Split ``"component.port"`` into its two parts, or raise PortError."""
    if not isinstance(full_name, str) or full_name.count(".") != 1:
        raise PortError(f"port names are written 'component.port'; got {full_name!r}.")
    comp, port = full_name.split(".")
    if not comp or not port:
        raise PortError(f"port names are written 'component.port'; got {full_name!r}.")
    return comp, port
