"""The per-process cache of scenario builds (phmassage.tasks.build_cache) and the sweep worker's warm-up.

Oracle of the scenario tests: the same build with the cache emptied first (:func:`build_cache.clear`),
compared bit for bit (``np.array_equal``): the joint reference at its samples and between them,
the initial state and the network's right-hand side there.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from phmassage.tasks import build_cache
from phmassage.tasks.scenarios import build_scenario

DURATION = 0.5  # s: 101 reference samples


@pytest.fixture(autouse=True)
def _empty_cache():
    build_cache.clear()
    yield
    build_cache.clear()


def _fresh(*args, **kwargs):
    """The build with an empty cache (what every build computed before the cache)."""
    build_cache.clear()
    return build_scenario(*args, **kwargs)


def _assert_same_build(a, b):
    ra, rb = a.network.components["controller"].reference, b.network.components["controller"].reference
    ts = np.linspace(-0.1, DURATION + 0.1, 257)  # the samples, between them and the held ends
    assert np.array_equal(np.array([ra.value(t) for t in ts]), np.array([rb.value(t) for t in ts]))
    assert np.array_equal(np.array([ra.derivative(t) for t in ts]), np.array([rb.derivative(t) for t in ts]))
    assert np.array_equal(a.x0, b.x0)
    assert a.network.components["controller"].contraction == b.network.components["controller"].contraction
    mode = a.network.initial_mode(a.x0)
    assert np.array_equal(a.network.rhs(0.3, a.x0, mode), b.network.rhs(0.3, b.x0, mode))


@pytest.mark.parametrize("controller", ["A", "C"])
def test_a_cached_build_equals_a_fresh_one(controller):
    """A second build of the same reference (another damping) takes the cached inverse kinematics
    and model, and is the fresh build bit for bit."""
    build_scenario("lying", "pressing", controller=controller, duration=DURATION)
    cached = build_scenario(
        "lying", "pressing", controller=controller, duration=DURATION, overrides={"controller.damping": 4.0}
    )
    counts = build_cache.info()
    assert counts["joint_reference"] == build_cache.CacheInfo(hits=1, misses=1, entries=1)
    assert counts["arm_model"].hits == 1 and counts["gravity_samples"].hits == 1
    fresh = _fresh(
        "lying", "pressing", controller=controller, duration=DURATION, overrides={"controller.damping": 4.0}
    )
    _assert_same_build(cached, fresh)


@pytest.mark.parametrize(
    "override",
    [
        ("motion.amplitude", 0.004),
        ("motion.preload", 0.008),
        ("site.offset_x", 0.01),
        ("site.target_force", 15.0),
        ("site.compensate", False),
        ("site.reference_rate", 150.0),
        ("tissue.stiffness", 6.0e3),
        ("tissue.exponent", 1.3),
        ("controller.stiffness", [150.0, 120.0, 80.0, 80.0]),
        ("human.stiffness", [5.0e3, 5.0e3, 1.0e4]),
    ],
)
def test_each_input_of_the_reference_is_in_its_key(override):
    """A value that changes the head reference is a miss: after the default build, the build with
    `override` solves its own reference and equals its fresh build (oracle: that fresh build)."""
    build_scenario("lying", "pressing", duration=DURATION)
    changed = build_scenario("lying", "pressing", duration=DURATION, overrides=[override])
    assert build_cache.info()["joint_reference"].misses == 2
    _assert_same_build(changed, _fresh("lying", "pressing", duration=DURATION, overrides=[override]))


def test_another_duration_or_task_is_a_miss():
    """The sample times and the motion are in the key (oracle: the fresh builds)."""
    build_scenario("lying", "pressing", duration=DURATION)
    longer = build_scenario("lying", "pressing", duration=0.6)
    knead = build_scenario("lying", "kneading", duration=DURATION)
    assert build_cache.info()["joint_reference"] == build_cache.CacheInfo(hits=0, misses=3, entries=3)
    assert longer.network.components["controller"].reference.t_span == (0.0, 0.6)
    ref = knead.network.components["controller"].reference
    fresh = _fresh("lying", "kneading", duration=DURATION).network.components["controller"].reference
    assert np.array_equal(ref.value(0.37), fresh.value(0.37))


def test_an_unreachable_reference_fails_the_same_way_when_cached():
    """The cached failed path gives the same error text as the first build (oracle: that text)."""
    from phmassage.errors import ParameterError

    far = {"motion.amplitude": 0.5, "sim.allow_implausible": True}
    with pytest.raises(ParameterError) as first:
        build_scenario("lying", "pressing", duration=DURATION, overrides=far)
    with pytest.raises(ParameterError) as second:
        build_scenario("lying", "pressing", duration=DURATION, overrides=far)
    assert str(first.value) == str(second.value)
    assert "out of the arm's reach" in str(first.value)
    assert build_cache.info()["joint_reference"].hits == 1


def test_cached_arrays_are_read_only():
    """Nobody can change a shared entry in place (oracle: numpy refuses the write)."""
    build_scenario("lying", "pressing", duration=DURATION)
    [(targets, path)] = build_cache.values("joint_reference")
    for a in (targets, path.q, path.errors):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0.0


def test_lookup_counts_bounds_and_clears(monkeypatch):
    """Hits, misses and the LRU bound (oracle: the calls made)."""
    calls = []

    def make(k):
        return lambda: calls.append(k) or k

    monkeypatch.setattr(build_cache, "MAX_ENTRIES", 2)
    assert build_cache.lookup("k", 1, make(1)) == 1
    assert build_cache.lookup("k", 2, make(2)) == 2
    assert build_cache.lookup("k", 1, make(1)) == 1  # hit; 1 is now the most recent
    assert build_cache.lookup("k", 3, make(3)) == 3  # drops 2
    assert build_cache.lookup("k", 2, make(2)) == 2  # computed again
    assert calls == [1, 2, 3, 2]
    assert build_cache.info()["k"] == build_cache.CacheInfo(hits=1, misses=4, entries=2)
    assert build_cache.lookup("k", None, make(9)) == 9 and build_cache.info()["k"].entries == 2
    build_cache.clear()
    assert build_cache.info() == {}


def test_fingerprint_tells_values_apart_bit_for_bit():
    """Equal values give equal keys; any difference in bits, dtype, shape or type a different one;
    what it cannot see into gives None (oracle: the values)."""

    @dataclasses.dataclass(frozen=True)
    class Frozen:
        a: float
        b: np.ndarray

    @dataclasses.dataclass
    class Loose:
        a: float

    fp = build_cache.fingerprint
    x = np.array([0.5, 2.0])
    assert fp(Frozen(1.0, x)) == fp(Frozen(1.0, x.copy()))
    assert hash(fp(Frozen(1.0, x))) == hash(fp(Frozen(1.0, x.copy())))
    different = [
        fp(Frozen(1.0, np.array([0.5, np.nextafter(2.0, 3.0)]))),
        fp(Frozen(-1.0, x)),
        fp(Frozen(1.0, x.astype(np.float32))),
        fp(Frozen(1.0, x.reshape(2, 1))),
        fp((1.0, x)),
    ]
    assert all(d is not None and d != fp(Frozen(1.0, x)) for d in different)
    assert fp(0.0) != fp(-0.0) and fp(1) != fp(1.0) and fp(True) != fp(1)
    assert fp(Loose(1.0)) is None and fp(lambda d: d) is None and fp((1.0, object())) is None


def test_the_sweep_worker_builds_each_point_once_with_plain_kernels(monkeypatch):
    """With the plain kernels the worker's warm-up reads the configuration only: one build per point
    (oracle: the builds counted)."""
    from phmassage.tasks import scenarios
    from phmassage.tasks.sweep import worker

    monkeypatch.setenv("PHMASSAGE_KERNELS", "python")
    monkeypatch.setattr(worker, "_WARM", [])
    builds = []
    real = scenarios.build_scenario

    def counting(*args, **kwargs):
        builds.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(scenarios, "build_scenario", counting)
    row = worker.run_point(0, [("controller.damping", 4.0)], "pressing", "lying", "A", 0.2)
    assert row["error"] == "" and len(builds) == 1


def test_the_controller_takes_its_gravity_samples_computed_beforehand(arm):
    """`gravity_samples` = what the controller draws by default gives its contraction record
    (oracle: the controller without them); samples of another size are refused."""
    from phmassage.components.controller import ImpedanceController
    from phmassage.components.controller.contraction import sample_gravity
    from phmassage.errors import ParameterError

    gains = dict(stiffness=[150, 150, 80, 80], damping=[8, 8, 3, 3], reference=[0.0, 0.3, 0.0, 0.6])
    own = ImpedanceController(arm, "A", **gains)
    given = ImpedanceController(arm, "A", **gains, gravity_samples=sample_gravity(arm, 4, None, 256))
    assert given.contraction == own.contraction
    with pytest.raises(ParameterError, match="`gravity_samples`"):
        ImpedanceController(arm, "A", **gains, gravity_samples=sample_gravity(arm, 4, None, 16))
