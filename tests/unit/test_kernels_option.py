"""The `kernels` option reaches the network: build_scenario, ``sim.kernels``, ``--kernels``, sweeps.

Oracle: the kind the built network keeps (``network.kernels``, set by
``NetworkBuilder.build(kernels=...)``), the overrides the command line hands to the task layer,
and the refusals naming `kernels` (documented in ``build_scenario`` and ``SimulationParams``).
"""

from __future__ import annotations

import pytest

from phmassage.cli import main
from phmassage.errors import ParameterError
from phmassage.tasks.scenarios import build_scenario, configure


def test_build_scenario_passes_the_kind_to_the_builder():
    sc = build_scenario("lying", "pressing", duration=0.5, kernels="python")
    assert sc.network.kernels == "python" and sc.sim.kernels == "python"
    sc = build_scenario("lying", "pressing", duration=0.5, overrides=[("sim.kernels", "python")])
    assert sc.network.kernels == "python"
    rolling = build_scenario(
        "lying", "rolling", duration=0.5, kernels="python", overrides={"head.rolling": "ideal"}
    )
    assert rolling.network.network.kernels == "python"  # the ConstrainedNetwork's own network


def test_bad_kinds_are_refused_naming_kernels():
    with pytest.raises(ParameterError, match="`kernels` must be one of 'auto', 'numba', 'python'"):
        configure("lying", "pressing", kernels="fast")
    with pytest.raises(ParameterError, match="`kernels`"):
        configure("lying", "pressing", overrides=[("sim.kernels", "fast")])
    with pytest.raises(ParameterError, match="given twice: `kernels`"):
        configure("lying", "pressing", kernels="python", overrides=[("sim.kernels", "auto")])
    assert configure("lying", "pressing")["sim"].kernels == "auto"


def test_the_command_line_option_becomes_the_override(monkeypatch, capsys):
    seen = {}

    class _Report:
        def summary_text(self):
            return "ok"

    def fake_run_task(task, scenario, **options):
        seen.update(options)
        return _Report()

    monkeypatch.setattr("phmassage.tasks.run.run_task", fake_run_task)
    assert main(["run", "--kernels", "python", "--duration", "0.5"]) == 0
    assert "sim.kernels=python" in seen["overrides"]
    with pytest.raises(SystemExit) as exc:  # argparse: not one of the choices
        main(["run", "--kernels", "fast"])
    assert exc.value.code == 2
    assert "--kernels" in capsys.readouterr().err


def test_a_sweep_accepts_the_kind():
    from phmassage.tasks.sweep import make_spec

    spec = make_spec("pressing", grid=[("tissue.stiffness", [3e3, 5e3])], fixed=["sim.kernels=python"])
    assert ("sim.kernels", "python") in spec.overrides(0)
    with pytest.raises(ParameterError, match="`kernels`"):
        make_spec("pressing", grid=[("tissue.stiffness", [3e3])], fixed=["sim.kernels=fast"])


@pytest.mark.parametrize("controller", ["A", "C"])
def test_compiled_run_equals_plain_run(controller):
    """A 1-s default run (the contact make included) with compiled kernels equals the plain run:
    the same events and normal force to 1e-9 of its peak (oracle: the plain kernels, the reference
    path; variant A is bit for bit, C's compiled Newton–Schulz refresh differs in round-off)."""
    from phmassage import kernels
    from phmassage.tasks.report import analyze
    from phmassage.tasks.run import simulate_scenario

    if not kernels.numba_available():
        pytest.skip("numba not installed")
    out = {}
    for kind in ("python", "numba"):
        sc = build_scenario("lying", "pressing", controller=controller, duration=1.0, kernels=kind)
        assert sc.network.kernels == kind
        res = simulate_scenario(sc)
        out[kind] = (res, analyze(sc, res).normal_force)
    (rp, fp), (rn, fn) = out["python"], out["numba"]
    assert [e.guard for e in rp.events] == [e.guard for e in rn.events]
    assert [e.time for e in rn.events] == pytest.approx([e.time for e in rp.events], abs=1e-9)
    assert fp.shape == fn.shape and abs(fn - fp).max() <= 1e-9 * abs(fp).max()
    assert rn.ledger.residual_rel < 1e-6
