"""The embedded back-end: SQLite for job records (``store``, ``tenants``, ``webhooks``
tables), a pool of local GL worker processes (``pool``, ``worker``, ``messages``) and the
in-process wake-up of event streams (``notify``)."""
