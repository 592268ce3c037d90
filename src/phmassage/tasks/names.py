"""The names a user picks a run by: tasks, scenarios, controllers, sweep back ends and samplings.

One definition for the library (:mod:`~phmassage.tasks.references`,
:mod:`~phmassage.tasks.scenarios`, :mod:`~phmassage.tasks.sweep`) and the command line. This
module imports nothing, so that ``phmassage --help`` and argument parsing stay quick (no numpy,
scipy or Pinocchio before a run starts).

Examples
--------
>>> TASKS
('pressing', 'kneading', 'plucking', 'tapping', 'rolling')
>>> "cartesian" in CONTROLLERS
True
"""

from __future__ import annotations

__all__ = ["TASKS", "SCENARIOS", "CONTROLLERS", "BACKENDS", "SAMPLINGS"]

#: massage motions (docs/getting-started.md, "What to swap"); tapping and rolling: docs/physics.md
TASKS = ("pressing", "kneading", "plucking", "tapping", "rolling")

#: set-ups of the human body
SCENARIOS = ("lying", "sitting")

#: A, B, C: joint impedances; cartesian: impedance of the head position
CONTROLLERS = ("A", "B", "C", "cartesian")

#: back ends of a parameter sweep (:func:`phmassage.tasks.sweep.run_sweep`)
BACKENDS = ("serial", "processes", "dask")

#: how a sweep samples ranges (:func:`phmassage.tasks.sweep.sample_points`)
SAMPLINGS = ("lhs", "uniform")
