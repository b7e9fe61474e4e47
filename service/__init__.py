"""The HTTP service: FastAPI app, job store, embedded worker pool, client."""
