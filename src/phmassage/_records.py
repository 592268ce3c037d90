"""Building NamedTuple records on hot paths.

``new_record(Record, fields)`` is ``Record(*fields)`` for the tuple of *all* the record's fields,
without the Python-level ``__new__`` a NamedTuple generates (about 0.3 µs less per record): no
defaults are filled in and no count is checked, so it is for records built in one place from all
their fields.

>>> from typing import NamedTuple
>>> class P(NamedTuple):
...     x: float
...     y: float
>>> new_record(P, (1.0, 2.0)) == P(1.0, 2.0)
True
"""

__all__ = ["new_record"]

new_record = tuple.__new__
