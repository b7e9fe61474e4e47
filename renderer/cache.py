"""Per-process caches of decoded inputs, keyed by content hash and bounded in bytes.

A worker process keeps its meshes and textures between jobs: the same asset, builtin or file in
a later job is not decoded again. Entries are immutable (arrays are made read-only). A cache of
GL objects (``renderer.gl.depth``) gives each entry a ``release`` on eviction and pins the
entries a job draws with, so none is released under it."""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

from pydantic import BaseModel

V = TypeVar("V")


def spec_key(spec: BaseModel) -> str:
    """A content key for a mesh or texture spec: the sha256 of its canonical JSON (an asset
    spec is keyed by its id, which already is a sha256)."""
    asset = getattr(spec, "asset", None)
    if isinstance(asset, str):
        return f"{type(spec).__name__}:{asset}:{spec.model_dump_json(exclude={'asset'})}"
    return type(spec).__name__ + ":" + hashlib.sha256(spec.model_dump_json().encode()).hexdigest()


class LRU(Generic[V]):
    """Least-recently-used cache bounded by the sum of its entries' sizes. ``release`` is
    called on each entry that leaves it (evicted, or ``clear``)."""

    def __init__(
        self,
        max_bytes: int,
        size_of: Callable[[V], int],
        release: Callable[[V], None] | None = None,
    ) -> None:
        self.max_bytes = max_bytes
        self.size_of = size_of
        self.release = release
        self.items: OrderedDict[str, tuple[V, int]] = OrderedDict()
        self.pins: dict[str, int] = {}  # key → how many holders ``acquire`` gave it to
        self.bytes = 0
        self.hits = 0
        self.misses = 0
        self.lock = threading.Lock()

    def acquire(self, key: str, make: Callable[[], V]) -> tuple[V, bool]:
        """The entry and whether this call made it, pinned until ``unpin(key)``:
        kept while pinned even beyond ``max_bytes`` (an entry larger than the whole cache
        leaves at its last unpin)."""
        with self.lock:
            if key in self.items:
                self.items.move_to_end(key)
                self.hits += 1
                self.pins[key] = self.pins.get(key, 0) + 1
                return self.items[key][0], False
            self.misses += 1
        value = make()
        size = self.size_of(value)
        with self.lock:
            if key in self.items:  # made meanwhile by another thread: keep the first
                dropped = value
                value = self.items[key][0]
            else:
                dropped = None
                self.items[key] = (value, size)
                self.bytes += size
            self.pins[key] = self.pins.get(key, 0) + 1
            evicted = self._trim()
        if dropped is not None and self.release is not None:
            self.release(dropped)
        self._release(evicted)
        return value, True

    def unpin(self, key: str) -> None:
        """One holder is done with the entry; the cache trims to ``max_bytes``."""
        with self.lock:
            left = self.pins.pop(key, 0) - 1
            if left > 0:
                self.pins[key] = left
            evicted = self._trim()
        self._release(evicted)

    def clear(self) -> None:
        """Every entry out (and released), pinned or not: the owner of what they hold (a GL
        context) is going."""
        with self.lock:
            evicted = [value for value, _ in self.items.values()]
            self.items.clear()
            self.pins.clear()
            self.bytes = 0
        self._release(evicted)

    def _trim(self) -> list[V]:
        """Least recently used unpinned entries out until the cache fits (under the lock)."""
        evicted = []
        for key in list(self.items):
            if self.bytes <= self.max_bytes:
                break
            if key in self.pins:
                continue
            value, size = self.items.pop(key)
            self.bytes -= size
            evicted.append(value)
        return evicted

    def _release(self, values: list[V]) -> None:
        if self.release is not None:
            for value in values:
                self.release(value)

    def get_or_make(self, key: str, make: Callable[[], V]) -> V:
        with self.lock:
            if key in self.items:
                self.items.move_to_end(key)
                self.hits += 1
                return self.items[key][0]
            self.misses += 1
        value = make()
        size = self.size_of(value)
        if size > self.max_bytes:
            return value
        with self.lock:
            if key not in self.items:
                self.items[key] = (value, size)
                self.bytes += size
            evicted = self._trim()
        self._release(evicted)
        return value
