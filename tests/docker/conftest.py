"""tests/docker: the images, built on a base made from Debian's packages
(scripts/docker-base.sh: no Docker Hub), and docker/compose.yaml run on loopback."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import tarfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCKER = shutil.which("docker")
COMPOSE = shutil.which("docker-compose")
TAG = "test"
"""The images are texgen-NAME:test, so a test never replaces a user's :latest."""
IMAGES = ("redis", "s3", "api", "worker")
"""compose.yaml's images (Flower runs in the API's)."""
CONTEXT = (
    "pyproject.toml", "README.md", "renderer", "schemas", "service", "docker", "clients/python"
)  # fmt: skip
"""What the Dockerfiles COPY: the build context is these alone, not the work tree (.venv)."""
LOCAL_CAS = Path("/usr/local/share/ca-certificates")


def docker_problem() -> str | None:
    if not DOCKER:
        return "docker is not installed"
    if not COMPOSE:
        return "docker-compose is not installed"
    if subprocess.run([DOCKER, "info"], capture_output=True, timeout=60).returncode != 0:
        return "no Docker daemon answers"
    return None


def need_docker() -> None:
    """Skip without docker, docker-compose or a daemon (a bare pytest), fail in CI (.ci/run
    sets TEXGEN_REQUIRE_DOCKER, and `make test` installs them and starts dockerd)."""
    problem = docker_problem()
    if problem is None:
        return
    if os.environ.get("TEXGEN_REQUIRE_DOCKER"):
        pytest.fail(problem)
    pytest.skip(problem)


def extra_ca() -> str:
    """The CAs the builds' pip and apt need where this machine's network does (a proxy's):
    the PEM file TEXGEN_DOCKER_CA names, else those this machine added to its trust store."""
    named = os.environ.get("TEXGEN_DOCKER_CA")
    files = [Path(named)] if named else sorted(LOCAL_CAS.glob("*.crt"))
    return "".join(f.read_text() for f in files)


def context_tar() -> bytes:
    """The build context: CONTEXT from the work tree (uncommitted changes included), without
    byte code."""

    def keep(info: tarfile.TarInfo) -> tarfile.TarInfo | None:
        parts = info.name.split("/")
        if "__pycache__" in parts or info.name.endswith((".pyc", ".egg-info")):
            return None
        info.uid = info.gid = 0
        info.uname = info.gname = ""
        return info

    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.GNU_FORMAT) as tar:
        for name in CONTEXT:
            tar.add(ROOT / name, arcname=name, filter=keep)
    return buf.getvalue()


def build(name: str, base: str, log: Path) -> None:
    env = dict(os.environ)
    if subprocess.run([str(DOCKER), "buildx", "version"], capture_output=True).returncode != 0:
        env["DOCKER_BUILDKIT"] = "0"  # no buildx (Debian's docker.io): the classic builder
    cmd = [str(DOCKER), "build", "--network", "host", "-f", f"docker/Dockerfile.{name}"]
    cmd += ["--build-arg", f"BASE_IMAGE={base}", "--build-arg", f"EXTRA_CA_CERT={extra_ca()}"]
    cmd += ["-t", f"texgen-{name}:{TAG}", "-"]
    before = image_id(f"texgen-{name}:{TAG}")
    with log.open("wb") as out:
        r = subprocess.run(cmd, input=context_tar(), stdout=out, stderr=subprocess.STDOUT, env=env)
    if r.returncode != 0:
        pytest.fail(f"docker build {name} failed:\n{log.read_text()[-4000:]}")
    if before and before != image_id(f"texgen-{name}:{TAG}"):
        # the image this tag named before, now untagged: no pile of them session after session
        subprocess.run([str(DOCKER), "rmi", before], capture_output=True)


def image_id(ref: str) -> str | None:
    cmd = [str(DOCKER), "image", "inspect", "--format", "{{.Id}}", ref]
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.stdout.strip() if r.returncode == 0 else None


@pytest.fixture(scope="session")
def images(tmp_path_factory: pytest.TempPathFactory) -> dict[str, float]:
    """Builds the base (or takes TEXGEN_DOCKER_BASE, e.g. the official python image where Docker
    Hub answers) and every image of compose.yaml on it; seconds per step. Once per session, on
    the layers of the sessions before."""
    need_docker()
    logs = tmp_path_factory.mktemp("docker-build")
    seconds: dict[str, float] = {}
    base = os.environ.get("TEXGEN_DOCKER_BASE")
    if not base:
        base = "texgen-base:bookworm"
        t0 = time.monotonic()
        r = subprocess.run(
            [str(ROOT / "scripts" / "docker-base.sh"), base], capture_output=True, text=True
        )
        assert r.returncode == 0, f"scripts/docker-base.sh failed:\n{r.stderr[-4000:]}"
        seconds["base"] = time.monotonic() - t0
    for name in IMAGES:
        t0 = time.monotonic()
        build(name, base, logs / f"{name}.log")
        seconds[name] = time.monotonic() - t0
    return seconds
