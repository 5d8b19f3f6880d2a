"""What a run derives from the linear part alone, kept for the next run of the same model.

A run with force elements spends on its linear part — the roots of ``A`` for the step limits,
the exponential of the propagator, the block-diagonal form of :mod:`._block_form` — more than a
short compiled step loop costs (the 182-state cross slide: about 50 ms, against 20 ms for 0.5 s).
These depend only on matrices that repeated runs share (a sweep of forcing, friction or drive
limits on one machine), so :func:`memoized` keeps the last few results, keyed by :class:`ArrayKey`.
The results are made read-only: a caller cannot change what the next one receives.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np

_SIZE = 8  # results kept per function: a few models, or both propagators of a cut
_CACHES: list[OrderedDict] = []  # of every memoized function, for clear()


class ArrayKey:
    """Hashable key of arrays and scalars (``parts``): by identity for arrays that own read-only
    data (a model's frozen matrices; the key holds them, so the identity stays theirs), else by content.
    """

    __slots__ = ("_ids", "_hash", "_parts")

    def __init__(self, *parts: Any) -> None:
        digest = hashlib.blake2b(digest_size=16)
        ids = []
        for part in parts:
            if isinstance(part, np.ndarray) and not part.flags.writeable and part.base is None:
                ids.append(id(part))
                digest.update(b"id%d" % id(part))
            else:
                array = np.ascontiguousarray(part, dtype=float)
                digest.update(repr(array.shape).encode())
                digest.update(array.tobytes())
        self._parts, self._ids = parts, tuple(ids)
        self._hash = digest.digest()

    def __hash__(self) -> int:
        return hash(self._hash)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ArrayKey) and self._hash == other._hash


def _read_only(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif isinstance(value, tuple):
        for item in value:
            _read_only(item)
    elif hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            _read_only(getattr(value, name))
    return value


def memoized(function: Callable[..., Any]) -> Callable[..., Any]:
    """``function(*parts)`` computed once per distinct ``ArrayKey(*parts)`` among the last few (read-only)."""
    results: OrderedDict[ArrayKey, Any] = OrderedDict()
    _CACHES.append(results)

    def cached(*parts: Any) -> Any:
        key = ArrayKey(*parts)
        if key in results:
            results.move_to_end(key)
            return results[key]
        value = _read_only(function(*parts))
        results[key] = value
        if len(results) > _SIZE:
            results.popitem(last=False)
        return value

    cached.__doc__, cached.__name__ = function.__doc__, function.__name__
    return cached


def registered(cache: OrderedDict) -> OrderedDict:
    """``cache``, a module's own store of results kept across runs, emptied by :func:`clear` too."""
    _CACHES.append(cache)
    return cache


def clear() -> None:
    """Forget every kept result (a benchmark's cold start)."""
    for results in _CACHES:
        results.clear()
