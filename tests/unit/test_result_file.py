"""Corrupted result files: each refused by ``SimulationResult.load`` with the library's error.

Oracle: :mod:`phmassage.simulate.resultfile` — every damaged or falsified file raises
``FileFormatError`` (a ``PHMassageError``) naming the file, never a bare numpy, zip or JSON
exception; nothing is ever unpickled (a pickled object whose unpickling would leave a mark on
disk leaves none); a valid file still loads.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from phmassage.errors import FileFormatError, ParameterError, PHMassageError, ResourceError
from phmassage.simulate import SimulationResult, simulate
from phmassage.simulate.toys import PressedMass


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A 1 s pressed-mass run with contact events, saved; its arrays as written."""
    net = PressedMass(k_t=200.0)
    run = simulate(net, (0.0, 1.0), net.initial_state(), rtol=1e-8, n_points=51)
    path = tmp_path_factory.mktemp("saved") / "run.npz"
    run.save(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    return path, arrays


def _write(tmp_path, arrays, **changes):
    out = dict(arrays)
    for k, v in changes.items():
        if v is None:
            out.pop(k)
        else:
            out[k] = v
    path = tmp_path / "bad.npz"
    np.savez(path, **out)
    return path


def _meta(arrays, **changes):
    meta = json.loads(str(arrays["meta"]))
    meta.update(changes)
    return np.array(json.dumps(meta))


def test_valid_file_loads(saved):
    path, arrays = saved
    back = SimulationResult.load(path)
    assert back.t.size == arrays["t"].size and back.ledger.residual_max < 1e-6


class _Mark:
    """Unpickling this would create the file `path` (the test checks it never appears)."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def _corruptions(tmp_path, arrays):
    t, x, ledger = arrays["t"], arrays["x"], arrays["ledger"]
    nan_t = t.copy()
    nan_t[5] = np.nan
    back_t = t.copy()
    back_t[10], back_t[11] = back_t[11], back_t[10] - 0.5
    falsified = ledger.copy()
    falsified[len(t) // 2 :, 1] += 0.05  # a dissipated line cut by 0.05 J half-way
    mark = str(tmp_path / "unpickled")
    return {
        "x with 3 rows for its times": dict(x=x[:3]),
        "layout claiming 999 entries": dict(meta=_meta(arrays, layout=[["body.z", 999]])),
        "all-NaN times": dict(t=np.full_like(t, np.nan)),
        "one NaN time": dict(t=nan_t),
        "decreasing times": dict(t=back_t),
        "falsified ledger": dict(ledger=falsified),
        "truncated ledger": dict(ledger=ledger[:, :-1]),
        "pickled object array": dict(x=np.array([_Mark(mark)], dtype=object)),
        "pickled meta": dict(meta=np.array({"layout": 1}, dtype=object)),
        "text times": dict(t=t.astype(str)),
        "meta not JSON": dict(meta=np.array("{layout: ")),
        "meta lacks its layout": dict(meta=_drop_meta(arrays, "layout")),
        "unknown ledger line": dict(meta=_meta(arrays, ledger_lines=["bogus.x"] * ledger.shape[1])),
        "modes outside their names": dict(mode=arrays["mode"] + 5),
        "event outside the run": dict(meta=_meta(arrays, events=[{"time": 99.0}])),
        "no meta": dict(meta=None),
        "residual of another shape": dict(residual=arrays["residual"][:-1]),
    }, mark


def _drop_meta(arrays, key):
    meta = json.loads(str(arrays["meta"]))
    meta.pop(key)
    return np.array(json.dumps(meta))


def test_every_corruption_is_refused(saved, tmp_path):
    _, arrays = saved
    cases, mark = _corruptions(tmp_path, arrays)
    for what, changes in cases.items():
        path = _write(tmp_path, arrays, **changes)
        with pytest.raises(FileFormatError) as info:
            SimulationResult.load(path)
        msg = str(info.value)
        assert isinstance(info.value, PHMassageError) and f"`{path}`" in msg, (what, msg)
        assert "\n" not in msg, what
    assert not os.path.exists(mark)  # nothing was unpickled


def test_falsified_ledger_message_says_where(saved, tmp_path):
    _, arrays = saved
    ledger = arrays["ledger"].copy()
    ledger[-1, 1] += 0.05
    with pytest.raises(FileFormatError, match=r"ledger does not add up.*t = 1 s"):
        SimulationResult.load(_write(tmp_path, arrays, ledger=ledger))


@pytest.mark.parametrize(
    ("what", "content"),
    [
        ("truncated", None),
        ("not an archive", b"this is not a result\n" * 10),
        ("empty", b""),
        ("a single .npy", "npy"),
    ],
)
def test_damaged_bytes_are_refused(saved, tmp_path, what, content):
    path, _ = saved
    bad = tmp_path / "bad.npz"
    if content is None:
        data = path.read_bytes()
        bad.write_bytes(data[: len(data) // 2])
    elif content == "npy":
        np.save(tmp_path / "bad.npy", np.zeros(3))
        os.replace(tmp_path / "bad.npy", bad)
    else:
        bad.write_bytes(content)
    with pytest.raises(FileFormatError, match=f"`{bad}` is not a valid phmassage result"):
        SimulationResult.load(bad)


def test_text_file_named_npz_is_not_called_pickled(tmp_path):
    """Oracle: a text file holds no pickle; the message says it is not an .npz archive (before:
    'it holds pickled objects', numpy's reading of any unknown bytes)."""
    junk = tmp_path / "junk.npz"
    junk.write_text("junk")
    with pytest.raises(FileFormatError, match=r"not an \.npz archive \(it starts with b'junk'\)"):
        SimulationResult.load(junk)


def test_save_writes_the_path_given_and_load_reads_it(saved, tmp_path):
    """Oracle: save(p) writes p (a name without suffix gets .npz, as numpy does, and load(p) finds
    it); a missing folder is created; a .csv path is refused before anything is written (before:
    'r.csv.npz' was written silently and load('r.csv') failed; a missing folder was a raw
    FileNotFoundError)."""
    run = SimulationResult.load(saved[0])
    written = run.save(tmp_path / "new" / "deeper" / "r.npz")
    assert written == tmp_path / "new" / "deeper" / "r.npz" and written.is_file()
    assert run.save(tmp_path / "plain") == tmp_path / "plain.npz"
    np.testing.assert_array_equal(SimulationResult.load(tmp_path / "plain").x, run.x)
    for bad in ("r.csv", "out/r.txt"):
        with pytest.raises(ParameterError, match=r"`path` must end in \.npz .*Hint: `to_csv`"):
            run.save(tmp_path / bad)
        with pytest.raises(ParameterError, match=r"`path` must end in \.npz"):
            SimulationResult.load(tmp_path / bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new", "plain.npz"]


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(ResourceError, match="cannot read the result"):
        SimulationResult.load(tmp_path / "nothing.npz")
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(ResourceError, match="cannot read the result"):
        SimulationResult.load(tmp_path / "dir.npz")


def test_file_without_stored_residual_still_loads(saved, tmp_path):
    """Files written before the residual was stored: every other check still applies."""
    _, arrays = saved
    back = SimulationResult.load(_write(tmp_path, arrays, residual=None))
    np.testing.assert_array_equal(back.ledger.residual, arrays["residual"])
