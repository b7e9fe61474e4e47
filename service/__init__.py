"""The HTTP service, one axis per level (DESIGN §23): ``app`` composes ``api`` (FastAPI),
``backend`` (embedded | distributed), ``webhooks``, ``jobs``, ``files`` and ``core``."""
