"""phmassage.kernels: one law, run as Python or compiled; the kind chosen per network.

Oracle: the plain function is the reference; the compiled twin must give the same floats (to
round-off), and the option is validated with errors that name `kernels`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from phmassage import kernels
from phmassage.errors import ParameterError
from phmassage.kernels import Kernel, entry, jitable


@jitable
def _law(d, v, k):
    return k * d**1.5 * (1.0 + 0.3 * v)


@entry
def _fused(x, out):
    for i in range(x.shape[0]):
        out[i] = _law(x[i], 0.1, 2.0) + math.sqrt(abs(x[i]))
    return out.sum()


def test_python_kind_is_the_plain_function():
    """`get("python")` is the function written, and calling the Kernel runs it."""
    assert isinstance(_fused, Kernel)
    assert _fused.get("python") is _fused.py
    x = np.linspace(0.0, 1.0, 7)
    expected = sum(2.0 * v**1.5 * 1.03 + math.sqrt(v) for v in x)
    assert _fused(x, np.empty(7)) == pytest.approx(expected, rel=1e-15)


@pytest.mark.skipif(not kernels.numba_available(), reason="numba not installed")
def test_compiled_twin_equals_python():
    """The numba-compiled kernel (calling a jitable law) equals the plain one to 1e-14."""
    x = np.random.default_rng(3).uniform(0.0, 2.0, 50)
    a, b = np.empty(50), np.empty(50)
    s_py = _fused.get("python")(x, a)
    s_jit = _fused.get("numba")(x, b)
    np.testing.assert_allclose(b, a, rtol=1e-14, atol=0)
    assert s_jit == pytest.approx(s_py, rel=1e-14)


def test_resolve_kind_validates_and_honours_environment(monkeypatch):
    """Unknown kinds are refused naming `kernels`; PHMASSAGE_KERNELS=python makes auto pick python."""
    with pytest.raises(ParameterError, match="`kernels`"):
        kernels.resolve_kind("fast")
    monkeypatch.setenv("PHMASSAGE_KERNELS", "python")
    assert kernels.resolve_kind("auto") == "python"
    monkeypatch.delenv("PHMASSAGE_KERNELS")
    assert kernels.resolve_kind("auto") == "python"  # the measured faster kind for short runs
    if kernels.numba_available():
        monkeypatch.setenv("PHMASSAGE_KERNELS", "numba")
        assert kernels.resolve_kind("auto") == "numba"
    monkeypatch.setenv("PHMASSAGE_KERNELS", "fast")
    with pytest.raises(ParameterError, match="`PHMASSAGE_KERNELS`"):
        kernels.resolve_kind("auto")
    with pytest.raises(ParameterError, match="`kind`"):
        _fused.get("auto")


def test_build_binds_components_and_refuses_unknown_kind():
    """`NetworkBuilder.build(kernels=...)` resolves the kind once, calls `bind_kernels` on every
    component that has it, keeps the kind on the network; an unknown kind is refused before
    anything is built."""
    from phmassage.components.linear import Mass, Spring
    from phmassage.network import NetworkBuilder

    bound = []

    class BoundMass(Mass):
        def bind_kernels(self, kind):
            bound.append(kind)

    def builder():
        b = NetworkBuilder()
        b.add("m", BoundMass(1.0, ports=("p",)))
        b.add("k", Spring(10.0, ports=("p",)))
        b.connect("m.p", "k.p")
        return b

    net = builder().build(kernels="python")
    assert net.kernels == "python" and bound == ["python"]
    with pytest.raises(ParameterError, match="`kernels`"):
        builder().build(kernels="jax")
    assert bound == ["python"]


def test_cache_present_looks_for_index_files(tmp_path, monkeypatch):
    """`cache_present` is False on an empty NUMBA_CACHE_DIR and True once an index file is there."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not kernels.cache_present()
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "laws.f-1.py311.nbi").write_bytes(b"")
    assert kernels.cache_present()


def test_cli_says_when_it_compiles(tmp_path, monkeypatch, capsys):
    """With an empty cache and numba, `phmassage run` says on stderr that it compiles; with
    `--kernels python` it says nothing (the note is decided before the run: run_task is stubbed)."""
    import phmassage.cli as cli
    import phmassage.tasks.run as run

    class _Report:
        def summary_text(self):
            return "ok"

    monkeypatch.setattr(run, "run_task", lambda *a, **k: _Report())
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("PHMASSAGE_KERNELS", "numba")
    assert cli.main(["run", "--no-plots", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert ("compiling the law kernels" in err) == kernels.numba_available()
    assert cli.main(["run", "--no-plots", "--kernels", "python", "--out", str(tmp_path / "o")]) == 0
    assert "compiling" not in capsys.readouterr().err
