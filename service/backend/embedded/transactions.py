"""The embedded store's write transactions: one SQLite connection, one lock, and checks
that must be one step with the write they allow (DESIGN §28: exact quotas)."""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from service.files.space import DiskRoom, out_of_space


class Transactions:
    db: sqlite3.Connection
    lock: threading.RLock
    notifier: Any
    room: DiskRoom | None
    depth: int  # open transactions: 0, 1 (tx), more (savepoints in it)
    pending: list[str]  # the jobs a transaction touched: their waiters are woken after it

    @contextmanager
    def tx(self) -> Iterator[sqlite3.Connection]:
        """One write transaction (``BEGIN IMMEDIATE``: SQLite's write lock from the start);
        waiters on the jobs it touched are woken after commit. Inside another (``exclusive``)
        it is a savepoint of that one: a failure undoes its own writes only."""
        with self.lock:
            if self.depth:
                yield from self._nested()
                return
            self.pending = []
            if self.room is not None:
                self.room.before_write()
            self.db.execute("BEGIN IMMEDIATE")
            self.depth = 1
            try:
                yield self.db
                self.db.execute("COMMIT")
            except BaseException as exc:
                if self.db.in_transaction:  # SQLITE_FULL has rolled it back already
                    self.db.execute("ROLLBACK")
                if self.room is not None and out_of_space(exc):
                    self.room.release()  # the next try has the reserve's room
                raise
            finally:
                self.depth = 0
            touched, self.pending = set(self.pending), []
        for job_id in touched:
            self.notifier.notify(job_id)

    def _nested(self) -> Iterator[sqlite3.Connection]:
        name = f"tx{self.depth}"
        self.db.execute(f"SAVEPOINT {name}")
        self.depth += 1
        try:
            yield self.db
        except BaseException:
            self.db.execute(f"ROLLBACK TO {name}")
            raise
        finally:
            self.depth -= 1
            self.db.execute(f"RELEASE {name}")

    @contextmanager
    def exclusive(self) -> Iterator[None]:
        """A check and the write it allows as one transaction (DESIGN §28: exact quotas):
        what is read inside sees no other writer's change until it commits."""
        with self.tx():
            yield
