"""The back-ends behind one interface: ``protocols`` (the ``Store`` and ``JobQueue``
protocols) and ``rows`` (what they hold), with one implementation per side: ``embedded``
(SQLite and a local process pool) and ``distributed`` (Redis and Celery). Kept empty: worker
processes import through here."""
