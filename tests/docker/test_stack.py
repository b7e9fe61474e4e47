"""docker/compose.yaml, built and run (DESIGN §20): Redis, SeaweedFS, the API, two workers and
Flower on loopback (with docker/compose.host.yaml: host networking, ports chosen here); a job
submitted to the API is rendered by a worker container and its frame downloaded through the
API, while the API and the workers share no volume: the frame can only have come through the
bucket."""

from __future__ import annotations

import json
import os
import secrets
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import httpx
import pytest
import s3fs

from testing.launch import free_port
from tests.docker.conftest import COMPOSE, DOCKER, ROOT, TAG

pytestmark = [pytest.mark.slow, pytest.mark.timeout(3600)]

SCENE: dict[str, Any] = {
    "mesh": {"builtin": "cube"},
    "textures": {"grid": {"builtin": "uv-grid", "size": 32}},
    "layers": [{"effect": "matrix", "texture": "grid", "scroll_per_s": [0.25, 0]}],
    "frames": {"times": [0.0, 0.5]},
    "output": {"width": 32, "height": 32, "formats": ["png", "usdz"], "texcoords": "npz"},
}
WORKERS = 2
FILES = ["-f", str(ROOT / "docker" / "compose.host.yaml")]
PNG = b"\x89PNG\r\n\x1a\n"


def free_ports(offsets: list[int]) -> int:
    """A free loopback port P such that P + each offset is free too (SeaweedFS's ports)."""
    for _ in range(200):
        first = secrets.randbelow(20000) + 20000
        socks = []
        try:
            for port in (first + o for o in offsets):
                s = socket.socket()
                socks.append(s)
                s.bind(("127.0.0.1", port))
            return first
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError(f"no free ports at {offsets}")


@dataclass
class Stack:
    project: str
    env: dict[str, str] = field(repr=False)
    api: str
    flower: str
    s3_port: int
    secret: str = field(repr=False)

    def compose(self, *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
        cmd = [str(COMPOSE), "-p", self.project, *FILES]
        return subprocess.run(
            [*cmd, *args], env=self.env, capture_output=True, text=True, timeout=timeout
        )

    def containers(self, service: str) -> list[dict[str, Any]]:
        ids = self.compose("ps", "-q", service).stdout.split()
        assert ids, f"no {service} container\n{self.logs()}"
        r = subprocess.run([str(DOCKER), "inspect", *ids], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        found: list[dict[str, Any]] = json.loads(r.stdout)
        return found

    def logs(self) -> str:
        r = self.compose("logs", "--no-color", "--tail", "60", timeout=60)
        return (r.stdout + r.stderr)[-12000:]

    def exited(self) -> list[str]:
        label = f"label=com.docker.compose.project={self.project}"
        cmd = [str(DOCKER), "ps", "-a", "--filter", label, "--filter", "status=exited"]
        r = subprocess.run([*cmd, "--format", "{{.Names}}"], capture_output=True, text=True)
        return r.stdout.split()


@pytest.fixture(scope="module")
def stack(images: dict[str, float]) -> Iterator[Stack]:
    """compose.yaml up (the images built by ``images``) until /readyz answers 200; down -v
    after the module, whatever happened."""
    api_port, flower_port, s3_port = free_port(), free_port(), free_ports([*range(9), 10008])
    secret = "s3cret-" + secrets.token_hex(8)
    env = {
        **os.environ,
        "TEXGEN_TAG": TAG,
        "TEXGEN_PORT": str(api_port),
        "TEXGEN_REDIS_PORT": str(free_port()),
        "TEXGEN_FLOWER_PORT": str(flower_port),
        "TEXGEN_S3_PORT": str(s3_port),
        "TEXGEN_HOST": "127.0.0.1",
        "AWS_ACCESS_KEY_ID": "texgen",
        "AWS_SECRET_ACCESS_KEY": secret,
    }
    s = Stack(
        f"texgen-test-{secrets.token_hex(3)}",
        env,
        api=f"http://127.0.0.1:{api_port}",
        flower=f"http://127.0.0.1:{flower_port}",
        s3_port=s3_port,
        secret=secret,
    )
    try:
        r = s.compose("up", "-d", "--no-build", "--scale", f"worker={WORKERS}")
        assert r.returncode == 0, f"compose up failed:\n{r.stdout}{r.stderr}\n{s.logs()}"
        deadline = time.monotonic() + 300
        last = ""
        while time.monotonic() < deadline:
            exited = s.exited()
            assert not exited, f"exited: {exited}\n{s.logs()}"
            try:
                ready = httpx.get(f"{s.api}/readyz", timeout=5)
                if ready.status_code == 200:
                    break
                last = ready.text
            except httpx.TransportError as exc:
                last = repr(exc)
            time.sleep(1)
        else:
            pytest.fail(f"/readyz never answered 200: {last}\n{s.logs()}")
        yield s
    finally:
        s.compose("down", "-v", "--remove-orphans", "-t", "10")


def test_the_api_and_the_workers_share_no_volume(stack: Stack) -> None:
    api = stack.containers("api")
    workers = stack.containers("worker")
    assert len(api) == 1 and len(workers) == WORKERS
    for c in [*api, *workers]:
        assert c["HostConfig"]["NetworkMode"] == "host"
        assert c["State"]["Running"], c["State"]

    def mounts(c: dict[str, Any]) -> set[str]:
        return {m.get("Name") or m["Source"] for m in c["Mounts"]}

    for w in workers:
        assert not mounts(api[0]) & mounts(w), (api[0]["Mounts"], w["Mounts"])
    # not even a volume of their own: each has its scratch TEXGEN_DATA_DIR in its own layer
    assert [c["Mounts"] for c in [*api, *workers]] == [[]] * (1 + WORKERS)
    envs = [dict(e.split("=", 1) for e in c["Config"]["Env"]) for c in [*api, *workers]]
    for e in envs:
        assert e["TEXGEN_RESULT_STORE"].startswith("s3://")
        assert e["TEXGEN_ASSET_STORE"].startswith("s3://")


def test_readyz_sees_every_worker_and_flower_answers(stack: Stack) -> None:
    ready = httpx.get(f"{stack.api}/readyz", timeout=10).json()
    assert len(ready["workers"]) == WORKERS, ready  # distinct names, though one host name
    assert httpx.get(f"{stack.flower}/healthcheck", timeout=10).text == "OK"


def test_a_job_renders_in_a_worker_container_and_downloads_through_the_bucket(
    stack: Stack,
) -> None:
    with httpx.Client(base_url=stack.api, timeout=30) as c:
        r = c.post("/v1/jobs", json=SCENE)
        assert r.status_code == 202, r.text
        job = r.json()
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            job = c.get(f"/v1/jobs/{job['id']}").json()
            if job["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.5)
        assert job["status"] == "succeeded", f"{job}\n{stack.logs()}"
        frame = c.get(job["links"]["frames"][0])
        assert frame.status_code == 200, frame.text
        assert frame.content.startswith(PNG)
        usdz = c.get(job["links"]["usd"])  # usd-core (pxr) is in the worker image
        assert usdz.status_code == 200 and usdz.content.startswith(b"PK\x03\x04"), usdz.text
    # and the frame is an object in the bucket, under the result store's prefix
    fs = s3fs.S3FileSystem(
        key="texgen",
        secret=stack.secret,
        client_kwargs={"endpoint_url": f"http://127.0.0.1:{stack.s3_port}"},
    )
    stored = fs.find("texgen/results")
    assert any(p.endswith(".png") for p in stored), stored


def compose_config(*files: str) -> dict[str, Any]:
    """What docker-compose makes of ``files`` (docker/…): no daemon needed."""
    import yaml

    if not COMPOSE:
        pytest.skip("docker-compose is not installed")
    cmd = [str(COMPOSE), "-p", "texgen-config"]
    for f in files:
        cmd += ["-f", str(ROOT / "docker" / f)]
    env = {**os.environ, "AWS_SECRET_ACCESS_KEY": "unused"}
    out = subprocess.run([*cmd, "config"], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    config: dict[str, Any] = yaml.safe_load(out.stdout)
    return config


@pytest.mark.parametrize("files", [("compose.yaml",), ("compose.host.yaml",)])
def test_compose_networks_and_redis_durability(files: tuple[str, ...]) -> None:
    """compose.yaml: its own bridge network, services by name, only the API and Flower
    published and only on the host's loopback; compose.host.yaml (the tests'): the same
    services on the host's network, everything on 127.0.0.1. Either way Redis fsyncs its AOF
    on every write."""
    services = compose_config(*files)["services"]
    assert set(services) == set(compose_config("compose.yaml")["services"])
    redis = " ".join(services["redis"]["command"])
    assert "--appendonly yes" in redis and "--appendfsync always" in redis
    host = files == ("compose.host.yaml",)
    for name, svc in services.items():
        assert (svc.get("network_mode") == "host") == host, name
        flags = [a.split("=", 1)[1] for a in svc.get("entrypoint") or [] if "--broker=" in a]
        broker = svc.get("environment", {}).get("TEXGEN_BROKER") or "".join(flags)
        if name not in ("redis", "s3"):
            assert broker.startswith("redis://127.0.0.1:" if host else "redis://redis:"), name
    if not host:
        published = {n: s["ports"] for n, s in services.items() if s.get("ports")}
        assert set(published) == {"api", "flower"}
        ips = [
            p["host_ip"] if isinstance(p, dict) else p.split(":")[0]
            for ps in published.values()
            for p in ps
        ]
        assert ips == ["127.0.0.1"] * 2, published
