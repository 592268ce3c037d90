"""Unit tests of SimulationResult and of simulate's argument checking."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from phmassage.errors import ParameterError, ResourceError
from phmassage.simulate import SimulationResult, simulate
from phmassage.simulate.toys import Oscillator, PressedMass


@pytest.fixture(scope="module")
def net():
    return PressedMass(k_t=200.0)


@pytest.fixture(scope="module")
def run(net):
    return simulate(net, (0.0, 3.0), net.initial_state(), rtol=1e-8, n_points=301)


def test_shapes_are_time_first(run):
    n_events = len(run.events)
    assert n_events == 6
    # 301 grid points + two per event (before and after the reset)
    assert run.t.shape == (301 + 2 * n_events,)
    assert run.x.shape == (run.t.size, 3)  # the ledger quadratures are not in x
    assert run.mode.shape == (run.t.size, 1)
    assert np.all(np.diff(run.t) >= 0)
    assert run.state("body.z").shape == (run.t.size, 1)
    np.testing.assert_array_equal(run.state("tissue.g")[:, 0], run.x[:, 2])


def test_event_samples_are_duplicated_with_both_modes(run):
    for e in run.events:
        i = np.flatnonzero(run.t == e.time)
        assert i.size == 2
        assert tuple(run.mode[i[0]]) == e.mode_before and tuple(run.mode[i[1]]) == e.mode_after
        assert abs(run.x[i[0], 0]) < 1e-12  # Δ = z = 0 at make and break


def test_unknown_state_name(run):
    with pytest.raises(ParameterError, match=r"unknown state `body\.q`.*Close matches: body\.z"):
        run.state("body.q")


def test_contact_intervals_match_events(run):
    iv = run.contact_intervals()
    makes = [e.time for e in run.events if e.guard == "tissue.make"]
    breaks = [e.time for e in run.events if e.guard == "tissue.break"]
    assert iv == list(zip(makes, breaks))
    assert run.contact_intervals("tissue") == iv
    with pytest.raises(ParameterError, match="`tissue2`"):
        run.contact_intervals("tissue2")
    assert run.mode_label(0) == "separated"


def test_evaluate_recomputes_per_sample_quantities(run, net):
    q = run.evaluate()
    assert q["switching.tissue"].shape == (run.t.size,)
    np.testing.assert_allclose(q["switching.tissue"], run.x[:, 0])
    np.testing.assert_allclose(q["storage.press"], run.ledger.line("storage.press"))
    assert q["outputs.tissue.force"].max() > 1.0  # the head presses with a few newtons
    assert q["xdot"].shape == (run.t.size, 3)


def test_save_load_round_trip(run, tmp_path):
    path = tmp_path / "run.npz"
    run.save(path)
    back = SimulationResult.load(path)
    np.testing.assert_array_equal(back.t, run.t)
    np.testing.assert_array_equal(back.x, run.x)
    np.testing.assert_array_equal(back.mode, run.mode)
    assert back.events == run.events
    assert back.status == run.status and back.message == run.message and back.method == run.method
    assert back.stats == run.stats
    assert back.ledger.line_names == run.ledger.line_names
    np.testing.assert_array_equal(back.ledger.residual, run.ledger.residual)
    assert back.contact_intervals() == run.contact_intervals()
    np.testing.assert_array_equal(back.state("body.p"), run.state("body.p"))
    with pytest.raises(ParameterError, match="`network`"):
        back.evaluate()
    assert back.evaluate(PressedMass(k_t=200.0))["storage.body"].shape == run.t.shape


def test_to_csv_is_a_tidy_table(run, tmp_path):
    path = tmp_path / "run.csv"
    run.to_csv(path)
    with open(path) as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[:5] == ["t", "mode.tissue", "body.z", "body.p", "tissue.g"]
    assert "ledger.dissipated.tissue" in header and header[-1] == "residual"
    assert len(rows) == run.t.size + 1
    assert float(rows[-1][0]) == run.t[-1]


def test_save_points_never_locate_events(net):
    """A coarse t_eval does not move event times (they come from the solver's dense output)."""
    fine = simulate(net, (0.0, 2.0), net.initial_state(), rtol=1e-9)
    coarse = simulate(net, (0.0, 2.0), net.initial_state(), rtol=1e-9, t_eval=[0.0, 1.0, 2.0])
    assert [e.time for e in coarse.events] == pytest.approx([e.time for e in fine.events], abs=1e-9)
    assert coarse.t.size == 3 + 2 * len(coarse.events)
    grid = simulate(net, (0.0, 1.0), net.initial_state(), save_dt=0.25)
    assert set(np.round([0.0, 0.25, 0.5, 0.75, 1.0], 12)) <= set(np.round(grid.t, 12))


def test_power_vector_matches_the_evaluate_dictionaries(net):
    """Oracle: the toy's two codings of its powers and storages, the closed-form vectors simulate
    integrates (``rhs_and_powers``, ``storages``) and the named dictionaries of ``evaluate``
    (what ``result.evaluate`` reads), agree at every sample of a run, bit for bit."""
    res = simulate(net, (0.0, 2.0), None, rtol=1e-9, n_points=11)
    for t, x, mode in zip(res.t, res.x, res.mode):
        mode = tuple(mode)
        ev = net.evaluate(t, x, mode)
        xdot, p = net.rhs_and_powers(t, x, mode)
        named = {"dissipated": ev.dissipated, "time": ev.time_power}
        assert [named[k][c] for k, c in (lab.split(".", 1) for lab in net.power_labels)] == list(p)
        assert list(ev.storage.values()) == list(net.storages(t, x, mode))
        np.testing.assert_array_equal(xdot, ev.xdot)
        np.testing.assert_array_equal(net.rhs_and_powers_stacked(t, x, mode), np.concatenate([xdot, p]))


# ---------------------------------------------------------------------- argument checking
def test_unknown_keyword_is_a_type_error(net):
    with pytest.raises(TypeError, match="rtoll"):
        simulate(net, (0.0, 1.0), net.initial_state(), rtoll=1e-6)


def test_x0_shape_message_names_the_components(net):
    with pytest.raises(
        ParameterError,
        match=r"^`x0` must have shape \(3,\) for this network \(body 2, tissue 1\); got \(2,\)\.$",
    ):
        simulate(net, (0.0, 1.0), np.zeros(2))
    with pytest.raises(ParameterError, match="`x0` must be finite; entry `body.p`"):
        simulate(net, (0.0, 1.0), [0.01, np.nan, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "Euler"}, r"`method` must be one of RK45, RK23, DOP853, Radau, BDF, LSODA, CVODE; got"),
        ({"rtol": -1.0}, "`rtol`"),
        ({"atol": np.ones(2)}, "`atol`"),
        ({"max_step": 0.0}, "`max_step`"),
        ({"min_dwell": -1.0}, "`min_dwell`"),
        ({"max_penetration": 0.0}, "`max_penetration`"),
        ({"n_points": 1}, "`n_points`"),
        ({"save_dt": -0.1}, "`save_dt`"),
        ({"t_eval": [0.5, 0.2]}, "`t_eval`"),
        ({"t_eval": [0.0, 5.0]}, "`t_eval` must lie within"),
        ({"n_points": 5, "save_dt": 0.1}, "at most one of"),
        ({"jacobian": "analytic", "method": "Radau"}, "`jacobian`"),
        ({"jacobian": "fd", "method": "RK45"}, "no effect with `method` = 'RK45'"),
        ({"mode0": (1,)}, "`mode0` is inconsistent"),
        ({"mode0": (0, 0)}, "`mode0` must have 1 entries"),
    ],
)
def test_option_errors(net, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        simulate(net, (0.0, 1.0), net.initial_state(), **kwargs)


def test_default_mode0_is_the_mode_of_x0(net):
    """Oracle: without `mode0` the initial mode is the one the switching function gives at x0
    (Δ = z < 0 here: contact), whatever `network.initial_state()` is (separated); before, simulate
    refused this x0 blaming a `mode0` that was not given."""
    x0 = np.array([-0.01, 0.0, 0.0])
    res = simulate(net, (0.0, 0.05), x0)
    assert res.success and tuple(res.mode[0]) == (1,)
    assert tuple(simulate(net, (0.0, 0.05)).mode[0]) == net.initial_mode() == (0,)


@pytest.mark.parametrize(
    ("mode0", "mode"), [(("contact",), (1,)), ("contact", (1,)), ((1,), (1,)), (np.array([1]), (1,))]
)
def test_mode0_by_name_or_index(net, mode0, mode):
    """Oracle: the toy's tissue modes are ('separated', 'contact'); a name selects its index."""
    res = simulate(net, (0.0, 0.05), np.array([-0.01, 0.0, 0.0]), mode0=mode0)
    assert tuple(res.mode[0]) == mode


@pytest.mark.parametrize(
    ("mode0", "match"),
    [
        (("touching",), r"`mode0`: `tissue` has no mode 'touching'; its modes are 'separated', 'contact'"),
        ((7,), r"`mode0`: the entry of `tissue` must be a mode index 0…1 or one of the names"),
        ((1.0,), r"`mode0`: the entry of `tissue`"),
        (5, r"`mode0` must have 1 entries \(one per switched component: `tissue` \('separated', 'cont"),
        (("separated",), "`mode0` is inconsistent with `x0`"),
    ],
)
def test_mode0_errors_name_the_valid_modes(net, mode0, match):
    """Oracle: a bad `mode0` is a ParameterError naming `mode0` and the modes (before: a ValueError
    of int() for a name)."""
    with pytest.raises(ParameterError, match=match):
        simulate(net, (0.0, 0.05), np.array([-0.01, 0.0, 0.0]), mode0=mode0)


@pytest.mark.parametrize("t_span", [(1.0, 0.0), (0.0, np.inf), "ab", (0.0,)])
def test_t_span_errors(net, t_span):
    with pytest.raises(ParameterError, match="`t_span`"):
        simulate(net, t_span, net.initial_state())


def test_validation_happens_before_any_evaluation():
    """A bad t_span is reported before the network is touched."""

    class Exploding(Oscillator):
        def evaluate(self, *a):
            raise AssertionError("evaluated")

        def initial_mode(self):
            raise AssertionError("touched")

    with pytest.raises(ParameterError, match="`t_span`"):
        simulate(Exploding(), (1.0, 0.0), [1.0, 0.0])
    with pytest.raises(ParameterError, match="`x0`"):
        simulate(Exploding(), (0.0, 1.0), [1.0])


def test_progress_bar_runs(net, capsys):
    res = simulate(net, (0.0, 0.5), net.initial_state(), progress=True)
    assert res.success
    res = simulate(net, (0.0, 0.5), net.initial_state(), progress=False)
    assert "simulate" not in capsys.readouterr().err


def test_repr_and_stats(run):
    assert "SimulationResult(status=0 (success)" in repr(run)
    # every switch starts a dwell window that ends the next segment at t_e + min_dwell
    assert run.stats.segments == 2 * len(run.events) + 1
    assert run.stats.rhs_calls >= run.stats.nfev > 0 and run.stats.wall_time > 0


def test_to_csv_creates_folders_and_refuses_unwritable_paths(run, tmp_path):
    """Oracle: `to_csv` follows `save`'s rule (one helper): a missing folder is created and the
    path returned; a parent that is a file is a ResourceError naming the path (before: raw
    FileNotFoundError / NotADirectoryError from numpy)."""
    written = run.to_csv(tmp_path / "new" / "deeper" / "run.csv")
    assert written == tmp_path / "new" / "deeper" / "run.csv" and written.is_file()
    (tmp_path / "plain").write_text("a file, not a folder")
    with pytest.raises(ResourceError, match=r"cannot write the table `.*plain/run\.csv`"):
        run.to_csv(tmp_path / "plain" / "run.csv")
    with pytest.raises(ResourceError, match=r"cannot write the result `.*plain/run\.npz`"):
        run.save(tmp_path / "plain" / "run.npz")
