"""Model curves memoised across records.

Every view of an inspection asks the same forward model for the same walls at the same
sampling: the model method's phase table and the adequacy check's curves (240 walls each),
the blind method's C1 curve and reference. A forward model is a deterministic function of
(wall, times), so each curve is computed once and reused; equal materials under equal heating
give the same forward object (``thermal.analysis_options.Material.forward``), so the key
holds from one record to the next. On the full demo's 34 twin views the quadrupole curves
were ~15 % of the analysis' time, each computed 34 times.

The key holds the forward model itself (kept alive while cached, so its id cannot be reused
by another model) and the exact bytes of the times; a bounded LRU keeps the memory to a few
tens of MB. Cached arrays are read-only: a caller that wants to change one copies it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable

import numpy as np

__all__ = ["memoised", "times_key"]

# ~16 kB a curve (1040 samples, or 2081 phase bins): 4096 entries stay under ~70 MB.
_MAX_ENTRIES = 4096
_entries: OrderedDict[tuple[Hashable, ...], np.ndarray] = OrderedDict()
_lock = threading.Lock()


def times_key(times_s: np.ndarray) -> tuple[str, tuple[int, ...], bytes]:
    """A hashable key of a sampling: dtype, shape and exact bytes."""
    t = np.ascontiguousarray(times_s)
    return t.dtype.str, t.shape, t.tobytes()


def _hashable(key: tuple[Hashable, ...]) -> bool:
    try:
        hash(key)
    except TypeError:  # e.g. a callable object defining __eq__ without __hash__
        return False
    return True


def memoised(key: tuple[Hashable, ...], compute: Callable[[], np.ndarray]) -> np.ndarray:
    """``compute()`` (a deterministic function of ``key``), computed once per key.

    An unhashable key (a forward model that cannot be hashed) is computed every time.
    """
    if not _hashable(key):
        return np.asarray(compute())
    with _lock:
        hit = _entries.get(key)
        if hit is not None:
            _entries.move_to_end(key)
            return hit
    value = np.array(compute())  # our own copy: the caller's array stays theirs
    value.flags.writeable = False
    with _lock:
        _entries[key] = value
        while len(_entries) > _MAX_ENTRIES:
            _entries.popitem(last=False)
    return value
