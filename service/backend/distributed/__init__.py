"""The distributed back-end: Redis for job records (``store``, ``tenants``, ``webhooks``: the
only code that knows Redis's key layout) and Celery for work (``queue``: the API side,
``tasks``: the GL worker side)."""
