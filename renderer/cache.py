"""Per-process caches of decoded inputs, keyed by content hash and bounded in bytes.

A worker process keeps its meshes and textures between jobs: the same asset, builtin or file in
a later job is not decoded again. Entries are immutable (arrays are made read-only)."""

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
    """Least-recently-used cache bounded by the sum of its entries' sizes."""

    def __init__(self, max_bytes: int, size_of: Callable[[V], int]) -> None:
        self.max_bytes = max_bytes
        self.size_of = size_of
        self.items: OrderedDict[str, tuple[V, int]] = OrderedDict()
        self.bytes = 0
        self.hits = 0
        self.misses = 0
        self.lock = threading.Lock()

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
            while self.bytes > self.max_bytes:
                _, (_, dropped) = self.items.popitem(last=False)
                self.bytes -= dropped
        return value
