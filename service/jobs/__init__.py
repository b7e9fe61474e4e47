"""The application layer, written once for both back-ends and without FastAPI: the services a
request reaches (``context``), submitting a scene (``submit``, ``scenes``, ``quotas``), what
ends a job (``outcome``), sweeps, retention and one attempt of a job (``attempt``)."""
