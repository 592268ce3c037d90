"""Foundation: the error hierarchy, validation helpers, ports, state layout, the CLI."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import phmassage
from phmassage import errors
from phmassage._validation import as_pose, as_vector, require_choice, require_positive, require_spd
from phmassage.ports import EFFORT_OUT, PortKind, PowerPort, split_full_name
from phmassage.system import StateLayout


def test_hierarchy():
    assert issubclass(errors.ParameterError, ValueError)
    assert issubclass(errors.PortError, errors.PHMassageError)
    assert issubclass(errors.DiracError, ValueError)
    assert issubclass(errors.SimulationError, RuntimeError)
    assert issubclass(errors.EnergyBalanceError, errors.PHMassageError)
    e = errors.SimulationError("boom", t=1.5, mode=0, hint="lower max_step")
    assert e.t == 1.5 and e.hint == "lower max_step"


def test_validation_messages_name_the_argument():
    with pytest.raises(errors.ParameterError, match="`stiffness` must be positive"):
        require_positive("stiffness", -300.0)
    with pytest.raises(errors.ParameterError, match=r"`x0` must have shape \(3,\); got \(2,\)"):
        as_vector("x0", [1.0, 2.0], 3)
    with pytest.raises(errors.ParameterError, match="`T`"):
        as_pose("T", np.diag([1.0, 1.0, 2.0, 1.0]))
    with pytest.raises(errors.ParameterError, match="positive definite"):
        require_spd("inertia", np.diag([1.0, -1.0]))
    with pytest.raises(errors.ParameterError, match="Did you mean 'lying'"):
        require_choice("scenario", "lyin", ["lying", "sitting"])


def test_ports_and_layout():
    p = PowerPort("tool", 6, EFFORT_OUT, PortKind.SPATIAL, "world")
    assert p.input_name == "twist" and p.output_name == "wrench"
    assert split_full_name("arm.tool") == ("arm", "tool")
    with pytest.raises(errors.PortError):
        split_full_name("armtool")
    with pytest.raises(errors.PortError):
        PowerPort("bad", 0)
    lay = StateLayout([("q", 2), ("p", 2)])
    assert lay.slice("p") == slice(2, 4)
    assert lay.entry_names() == ["q[0]", "q[1]", "p[0]", "p[1]"]
    with pytest.raises(errors.ParameterError, match="unknown state `pp`"):
        lay.slice("pp")


def test_cli_version_and_help():
    out = subprocess.run(
        [sys.executable, "-m", "phmassage.cli", "--version"], capture_output=True, text=True, check=True
    )
    assert phmassage.__version__ in out.stdout
    out = subprocess.run([sys.executable, "-m", "phmassage.cli", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "usage: phmassage" in out.stdout


def test_public_names_resolve():
    """Every name in ``phmassage.__all__`` resolves (lazily for the heavy ones)."""
    for name in phmassage.__all__:
        assert getattr(phmassage, name) is not None, name
    with pytest.raises(AttributeError):
        phmassage.no_such_name  # noqa: B018


def test_state_layout_refuses_bad_entries():
    """Oracle: a layout is distinct (name, size ≥ 0) pairs; a negative size shifted every later
    slice and a duplicate raised a bare ValueError before."""
    for entries, match in (
        ([("a", 3), ("b", -1)], "`state_layout` entry `b` has size -1"),
        ([("a", 1), ("a", 2)], "`state_layout` names the state `a` twice"),
        (["a"], r"`state_layout` must be a tuple of \(name, size\) pairs"),
        ([("a", True)], "`state_layout` entry `a` has size True"),
    ):
        with pytest.raises(errors.ParameterError, match=match):
            StateLayout(entries)
    assert StateLayout([("a", 0), ("b", np.int64(2))]).entries == (("a", 0), ("b", 2))


def test_a_port_kind_must_be_a_port_kind():
    """Oracle: `kind` is a PortKind; "banana" was accepted and failed with AttributeError at build."""
    with pytest.raises(errors.PortError, match=r"`kind` of port `a` must be a PortKind.*got 'banana'\."):
        PowerPort("a", 1, EFFORT_OUT, "banana")
    with pytest.raises(errors.PortError, match=r"got 'translational'; did you mean PortKind.TRANSLATIONAL\?"):
        PowerPort("a", 1, EFFORT_OUT, "translational")
    with pytest.raises(errors.PortError, match="`frame` of port `a` must be a string or None"):
        PowerPort("a", 1, EFFORT_OUT, PortKind.SPATIAL, 3)


def test_require_positive_scalar_refuses_arrays():
    """Oracle: where a number is meant an array is refused, even of one entry; arrays stay arrays."""
    assert require_positive("m", 2, scalar=True) == 2.0
    np.testing.assert_array_equal(require_positive("m", [2.0]), [2.0])
    for bad in ([2.0], np.array([2.0]), np.array([1.0, 2.0])):
        with pytest.raises(errors.ParameterError, match="`m` must be a number"):
            require_positive("m", bad, scalar=True)
