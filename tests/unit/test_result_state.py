"""SimulationResult.state by the CSV column names ("human.q[1]", slices), and a loaded result re-evaluated.

Oracles: the columns of ``result.x`` the layout assigns, the columns of the CSV file the result
writes, and the evaluation of the original result (a loaded one has no network of its own).
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from phmassage.components.human import HumanBody, HumanParams
from phmassage.errors import ParameterError
from phmassage.network import NetworkBuilder
from phmassage.simulate import SimulationResult, simulate


@pytest.fixture(scope="module")
def run():
    b = NetworkBuilder()
    b.add("human", HumanBody(HumanParams.lying()))
    b.export("human.surface", source=lambda t: np.array([0.0, 0.0, -5.0 * np.sin(t), 0.0, 0.0, 0.0]))
    net = b.build()
    x0 = net.initial_state()
    x0[3:6] = [0.3, -0.2, 0.1]
    return net, simulate(net, (0.0, 0.5), x0, rtol=1e-8, n_points=26)


def test_entries_and_slices_by_name(run):
    _, res = run
    np.testing.assert_array_equal(res.state("human.q"), res.x[:, 0:3])
    np.testing.assert_array_equal(res.state("human.q[1]"), res.x[:, 1])
    np.testing.assert_array_equal(res.state("human.p[0]"), res.x[:, 3])
    np.testing.assert_array_equal(res.state("human.q[1:3]"), res.x[:, 1:3])
    np.testing.assert_array_equal(res.state("human.p[:2]"), res.x[:, 3:5])
    np.testing.assert_array_equal(res.state("human.p[1:]"), res.x[:, 4:6])
    for bad in ("human.q[3]", "human.q[2:2]", "human.q[a]", "human.q[0:4]", "human.q[-1]"):
        with pytest.raises(ParameterError, match=r"does not select entries of `human.q` \(size 3\)"):
            res.state(bad)
    with pytest.raises(ParameterError, match=r"unknown state `human.r`"):
        res.state("human.r[0]")


def test_every_csv_state_column_by_its_header(run, tmp_path):
    _, res = run
    path = tmp_path / "result.csv"
    res.to_csv(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, table = rows[0], np.array(rows[1:], dtype=float)
    states = [c for c in header if c.startswith("human.")]
    assert states == ["human.q[0]", "human.q[1]", "human.q[2]", "human.p[0]", "human.p[1]", "human.p[2]"]
    for name in states:
        np.testing.assert_array_equal(res.state(name), table[:, header.index(name)])


def test_a_loaded_result_is_re_evaluated_with_its_network(run, tmp_path):
    net, res = run
    res.save(tmp_path / "r.npz")
    loaded = SimulationResult.load(tmp_path / "r.npz")
    assert loaded.network is None
    with pytest.raises(ParameterError, match="`network` is required"):
        loaded.evaluate()
    a, b = res.evaluate(), loaded.evaluate(net)
    assert set(a) == set(b)
    for key in ("storage.human", "dissipated.human", "port_power.human.surface", "outputs.human.surface"):
        np.testing.assert_array_equal(a[key], b[key])
    np.testing.assert_array_equal(loaded.state("human.q[2]"), res.state("human.q[2]"))
