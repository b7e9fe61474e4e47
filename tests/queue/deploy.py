"""Real deployments for the conformance suite: the embedded back-end (one ``texgen serve``)
and the distributed one (a private ``redis-server`` with AOF, ``texgen serve --broker`` and
``texgen worker`` subprocesses). Nothing is mocked, nothing runs in-thread."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx

from testing.launch import REDIS, RedisServer, Server, Worker
from tests.api.server import wait_for

__all__ = ["REDIS", "CeleryDeployment", "Deployment", "RedisServer", "Worker"]


class Deployment:
    """What the conformance tests drive, whatever the back-end."""

    kind = "embedded"

    def __init__(self, root: Path, **settings: Any) -> None:
        self.root = root
        # the suite submits the same scene again and expects a render each time
        self.settings = {"fault_injection": 1, "result_cache": 0, **settings}
        self.api = Server(root / "data", workers=2, **self.settings)

    def start(self) -> Deployment:
        self.api.start()
        return self

    def client(self, key: str | None = None) -> httpx.Client:
        """A client of the API (with ``key`` as its Bearer token)."""
        return self.api.client(headers={"Authorization": f"Bearer {key}"} if key else {})

    def store_args(self) -> list[str]:
        """The options ``texgen keys`` takes to reach this deployment's job store."""
        return ["--data-dir", str(self.api.data_dir)]

    def key(self, tenant: str, *scopes: str) -> str:
        """A new API key of ``tenant``, made with ``texgen keys create``."""
        from tests.keys import create_key

        return str(create_key(self.store_args(), tenant, *scopes)["key"])

    def child_of(self, c: httpx.Client, job_id: str, timeout: float = 30.0) -> int:
        """The pid of the process rendering ``job_id`` (waits until there is one)."""

        def find() -> int | None:
            for w in c.get("/readyz").json()["workers"]:
                if w["job"] == job_id and w["pid"]:
                    return int(w["pid"])
            return None

        pid: int = wait_for(find, timeout=timeout)
        return pid

    def restart_api(self) -> None:
        self.api.kill()
        self.api.start()

    def stop(self) -> None:
        self.api.stop()


class CeleryDeployment(Deployment):
    kind = "celery"

    def __init__(self, root: Path, workers: int = 1, concurrency: int = 2, **settings: Any):
        self.redis = RedisServer(root / "redis")
        super().__init__(root, **settings)
        self.n_workers, self.concurrency = workers, concurrency
        self.workers: list[Worker] = []
        self.extra: list[Server] = []
        self.worker_dirs = False
        # more environment for the API process and the workers (e.g. a skewed clock)
        self.api_env: dict[str, str] = {}
        self.worker_env: dict[str, str] = {}

    def env(self) -> dict[str, str]:
        """A worker's environment: its own data directory when ``worker_dirs`` (DESIGN §20:
        with the stores in a bucket, the API and each worker share no disk)."""
        env = {f"TEXGEN_{k.upper()}": str(v) for k, v in self.settings.items()}
        n = len(self.workers)
        env["TEXGEN_DATA_DIR"] = str(self.root / (f"worker{n}" if self.worker_dirs else "data"))
        env["TEXGEN_BROKER"] = self.redis.url
        return {**env, **self.worker_env}

    def start(self) -> CeleryDeployment:
        self.redis.start()
        self.settings["broker"] = self.redis.url
        self.api = Server(self.root / "data", workers=2, **self.settings)
        self.api.env.update(self.api_env)
        for _ in range(self.n_workers):
            self.add_worker()
        self.api.start()
        return self

    def start_without_workers(self) -> CeleryDeployment:
        """The API and Redis only (``/readyz`` stays 503 until a worker comes)."""
        self.redis.start()
        self.settings["broker"] = self.redis.url
        self.api = Server(self.root / "data", workers=2, **self.settings)
        self.api.env.update(self.api_env)
        self.api.start(wait_ready=False)
        return self

    def store_args(self) -> list[str]:
        return ["--broker", self.redis.url]

    def second_api(self) -> Server:
        """Another API process on the same Redis (the distributed back-end is stateless)."""
        srv = Server(self.root / "data2", workers=2, **self.settings)
        self.extra.append(srv)
        return srv.start(wait_ready=False)

    def add_worker(self) -> Worker:
        w = Worker(self.root, self.redis.url, self.env(), self.concurrency).start()
        self.workers.append(w)
        return w

    def child_of(self, c: httpx.Client, job_id: str, timeout: float = 30.0) -> int:
        import redis

        r = redis.Redis(port=self.redis.port, decode_responses=True)

        def find() -> int | None:
            status = r.hget(f"texgen:job:{job_id}", "status")
            who = r.hget(f"texgen:job:{job_id}", "worker")
            return int(who.rsplit(":", 1)[1]) if status == "running" and who else None

        pid: int = wait_for(find, timeout=timeout)
        return pid

    def stop(self) -> None:
        for srv in (self.api, *self.extra):
            srv.stop()
        for w in self.workers:
            w.stop()
        self.redis.stop()
