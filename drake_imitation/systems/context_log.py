"""What a system records, kept in the Context rather than on the system.

Drake's own `VectorLogSink` keeps its log in a cache entry that nothing
invalidates, and its publish events append to it: each Context has its own
log, so a diagram simulated twice, or in two contexts at once, records the
same. `ContextLog` is that, for any Python value a system records (samples,
per-body minima, timings), from publish or update events alike.
"""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer


def _never_recomputed(context, value):
    """A log is written by its system's events, never computed."""


class ContextLog:
    """A Python value per Context, declared on a system.

    Args:
        system: The LeafSystem, during its constructor.
        name: A description of what is logged.
        empty: Makes the value a new Context starts with (`list`, a
            function returning a dict, ...).
    """

    def __init__(self, system, name, empty=list):
        self._entry = system.DeclareCacheEntry(
            name,
            ValueProducer(
                allocate=lambda: AbstractValue.Make(empty()),
                calc=_never_recomputed,
            ),
            {system.nothing_ticket()},
        )

    def get(self, context):
        """The value in `context` (the system's own), to read or change."""
        value = self._entry.get_mutable_cache_entry_value(context)
        return value.GetMutableValueOrThrow()
