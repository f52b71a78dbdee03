"""The emitters of one estimation core with their wrappers, ROS-free.

The core is built with ``{output key: emit(stamp_ns, receipt_ns, *values)}``
(:mod:`.outputs`).  What attaches to it (the GNSS position pairing, the slip advice) does
not replace those functions: it *wraps* one by :meth:`Emitters.wrap`, a declared extension
point, and unwraps it by :meth:`Emitters.unwrap`.  The wrapped function of a key is the
base emitter passed through every wrapper in the order they were attached; after each
change the listeners (the vehicle mode, which keeps the functions it calls per message)
are told to read them again, so the per-message path calls the composed function directly.
"""
from __future__ import annotations

from typing import Callable, Dict, List, Mapping, Optional, Tuple

__all__ = ["Emitters"]

Emit = Callable[..., None]
#: wrapper(inner emit or None) -> the emit function to use instead (or None: none)
Wrapper = Callable[[Optional[Emit]], Optional[Emit]]


class Emitters:
    """The base emitters (``emit`` at construction) and the wrappers attached to them."""

    def __init__(self, emit: Mapping[str, Emit]):
        self._base: Dict[str, Emit] = dict(emit)
        self._wrappers: List[Tuple[str, Wrapper]] = []
        self._current: Dict[str, Optional[Emit]] = dict(self._base)
        self._listeners: List[Callable[[], None]] = []

    def get(self, key: str) -> Optional[Emit]:
        """The emit function of ``key`` in use (wrapped), or None: not produced."""
        return self._current.get(key)

    def base(self, key: str) -> Optional[Emit]:
        """The emit function of ``key`` given at construction (unwrapped), or None."""
        return self._base.get(key)

    def wrapped(self) -> Tuple[str, ...]:
        """The keys with a wrapper attached, in attachment order."""
        return tuple(k for k, _ in self._wrappers)

    def wrap(self, key: str, wrapper: Wrapper) -> None:
        """Attach ``wrapper`` to output ``key``: from now on ``key`` emits through
        ``wrapper(inner)``, inner being what it emitted through before."""
        self._wrappers.append((key, wrapper))
        self._rebuild()

    def unwrap(self, key: str, wrapper: Wrapper) -> None:
        """Detach ``wrapper`` from ``key`` (the others stay, in their order)."""
        self._wrappers = [(k, w) for k, w in self._wrappers if not (k == key and w == wrapper)]
        self._rebuild()

    def on_change(self, listener: Callable[[], None]) -> None:
        """Call ``listener()`` after each wrap / unwrap."""
        self._listeners.append(listener)

    def _rebuild(self) -> None:
        cur: Dict[str, Optional[Emit]] = dict(self._base)
        for key, w in self._wrappers:
            cur[key] = w(cur.get(key))
        self._current = cur
        for fn in self._listeners:
            fn()
