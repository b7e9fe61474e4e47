"""Service benchmark: overhead of a tiny job, an identical repeated job answered from the
result cache beside a rendered one, what API keys cost a request (auth + rate + quota +
audit, keys against off), the fair-share pick among 10,000 queued jobs of 100 tenants (both
job stores), start-up to first job, 2 workers vs 1, and frames/s of a 48-frame 1024² PNG job
against its bound, and the interactive path (``POST /v1/render`` of one 512² frame of every
example, interleaved, against the ``matrix`` example's), all against real ``texgen serve``
subprocesses on loopback.

    .venv/bin/python bench/service.py [--runs 30] [--jobs 12] [--frames 48] [--latency-only]
        [--tenants-only] [--interactive-only [--against CHECKOUT]] [--draws]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import httpx

from testing.launch import REDIS, RedisServer, Server
from tests.keys import create_key

CORES = os.cpu_count() or 1


def tiny(i: int = 0) -> dict[str, Any]:
    """1024 triangles (sphere, s = 4), 256², PNG, one frame; ``i`` varies the base colour so no
    two jobs share an idempotency hash."""
    return {
        "mesh": {"builtin": "sphere", "subdivisions": 4},
        "textures": {"t": {"builtin": "checker", "size": 256}},
        "layers": [{"effect": "matrix", "texture": "t", "scroll_per_s": [0.1, 0]}],
        "base_color": [1, 1, 1, 1 - (i % 1000) / 1e4],
        "output": {"width": 256, "height": 256, "formats": ["png"], "texcoords": "none"},
    }


def medium(i: int, frames: int = 4) -> dict[str, Any]:
    doc = tiny(i)
    doc["mesh"] = {"builtin": "sphere", "subdivisions": 16}
    doc["frames"] = {"count": frames, "fps": 24}
    doc["output"] = {"width": 512, "height": 512, "formats": ["png"], "texcoords": "npz"}
    return doc


def wait_done(c: httpx.Client, job_id: str, timeout: float = 600) -> dict[str, Any]:
    """Follow the job's SSE stream to its final event, then fetch the job."""
    with c.stream("GET", f"/v1/jobs/{job_id}/events", timeout=timeout) as r:
        for line in r.iter_lines():
            if line.startswith("event:") and line[6:].strip() in (
                "succeeded",
                "failed",
                "cancelled",
            ):
                break
    job: dict[str, Any] = c.get(f"/v1/jobs/{job_id}").json()
    return job


NO_CACHE = {"cache": "false"}  # these figures are about rendering: never a cache hit


def post(c: httpx.Client, doc: dict[str, Any]) -> dict[str, Any]:
    job: dict[str, Any] = c.post("/v1/jobs", json=doc, params=NO_CACHE).json()
    return job


def bench_cached(srv: Server, runs: int) -> dict[str, float]:
    """An identical repeated job (DESIGN §11): POST /v1/jobs answers from the first job's
    files, already succeeded, beside the same job rendered (cache=false, followed to its
    final event). Milliseconds per job, as a client sees it."""
    doc = tiny(777)
    hit_ms, render_ms = [], []
    with srv.client() as c:
        wait_done(c, c.post("/v1/jobs", json=doc).json()["id"])
        for _ in range(3):  # warm both paths
            c.post("/v1/jobs", json=doc).raise_for_status()
            wait_done(c, post(c, doc)["id"])
        for _ in range(runs):
            t0 = time.perf_counter()
            r = c.post("/v1/jobs", json=doc)
            hit_ms.append((time.perf_counter() - t0) * 1e3)
            assert r.status_code == 201 and r.json()["status"] == "succeeded", r.text
            t0 = time.perf_counter()
            wait_done(c, post(c, doc)["id"])
            render_ms.append((time.perf_counter() - t0) * 1e3)
    return {
        "hit_p50": statistics.median(hit_ms),
        "hit_p90": pct(hit_ms, 0.9),
        "render_p50": statistics.median(render_ms),
        "render_p90": pct(render_ms, 0.9),
    }


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


def bench_latency(srv: Server, runs: int) -> list[tuple[str, float, float, float]]:
    rows = []
    with srv.client() as c:
        for i in range(5):  # warm: programs compiled, textures cached, in both workers
            c.post("/v1/render", json=tiny(i)).raise_for_status()
        render_ms, own_ms, job_ms, job_own = [], [], [], []
        for i in range(runs):
            t0 = time.perf_counter()
            r = c.post("/v1/render", json=tiny(100 + i), params=NO_CACHE)
            render_ms.append((time.perf_counter() - t0) * 1e3)
            r.raise_for_status()
            own_ms.append(c.get(r.headers["location"]).json()["timings"]["total"])
            t0 = time.perf_counter()
            job = c.post("/v1/jobs", json=tiny(10_000 + i), params=NO_CACHE).json()
            done = wait_done(c, job["id"])
            c.get(done["links"]["frames"][0]).raise_for_status()
            job_ms.append((time.perf_counter() - t0) * 1e3)
            job_own.append(done["timings"]["total"])
    for name, total, own in (
        ("POST /v1/render (one request)", render_ms, own_ms),
        ("POST /v1/jobs + SSE + GET frame", job_ms, job_own),
    ):
        over = [a - b for a, b in zip(total, own, strict=True)]
        rows.append(
            (name, statistics.median(total), statistics.median(own), statistics.median(over))
        )
    return rows


def bench_startup(data: Path) -> tuple[float, float, float]:
    srv = Server(data, workers=2)
    t0 = time.perf_counter()
    srv.start()  # returns when /readyz answers 200
    t_ready = time.perf_counter()
    with srv.client() as c:
        r = c.post("/v1/render", json=tiny())
        r.raise_for_status()
    t_job = time.perf_counter()
    srv.stop()
    return (t_ready - t0), (t_job - t_ready), (t_job - t0)


def bench_throughput(
    data: Path, workers: int, jobs: int, rounds: int = 3, **env: Any
) -> tuple[float, float]:
    """Median jobs/s over ``rounds`` batches of ``jobs`` jobs, submitted at once."""
    srv = Server(data, workers=workers, **env).start()
    rates, walls = [], []
    try:
        with srv.client() as c:
            for i in range(workers * 2):
                wait_done(c, post(c, medium(90_000 + i))["id"])
            for r in range(rounds):
                t0 = time.perf_counter()
                ids = [post(c, medium(r * 1000 + i))["id"] for i in range(jobs)]
                for job_id in ids:
                    assert wait_done(c, job_id)["status"] == "succeeded"
                walls.append(time.perf_counter() - t0)
                rates.append(jobs / walls[-1])
    finally:
        srv.stop()
    return statistics.median(rates), statistics.median(walls)


FRAME_SCENE = {"subdivisions": 40, "size": 1024}


def frames_doc(frames: int, side: int = FRAME_SCENE["size"]) -> dict[str, Any]:
    """The frame-rate job: ``frames`` frames of the 102k-triangle sphere, PNG."""
    doc = tiny()
    doc["mesh"] = {"builtin": "sphere", "subdivisions": FRAME_SCENE["subdivisions"]}
    doc["frames"] = {"count": frames, "fps": 24}
    doc["output"] = {"width": side, "height": side, "formats": ["png"], "texcoords": "none"}
    return doc


INTERACTIVE_SIDE = 512
INTERACTIVE_TARGETS = {"occlusion": 1.5}  # × matrix (DESIGN §29); every other example: 2
INTERACTIVE_TARGET = 2.0


def interactive_doc(name: str, k: int, side: int = INTERACTIVE_SIDE) -> dict[str, Any]:
    """The example ``name`` as the playground sends it while the camera is dragged: one
    ``side``² frame, the eye turned ``k`` degrees about the target's vertical axis (the
    scene, its projectors and its textures unchanged)."""
    from renderer import example_scenes

    doc: dict[str, Any] = json.loads(example_scenes.text(name))
    camera = doc.setdefault("camera", {})
    eye = camera.get("eye", [0.0, 0.0, 3.0])
    target = camera.get("target", [0.0, 0.0, 0.0])
    a = math.radians(k)
    dx, dz = eye[0] - target[0], eye[2] - target[2]
    camera["eye"] = [
        target[0] + dx * math.cos(a) + dz * math.sin(a),
        eye[1],
        target[2] - dx * math.sin(a) + dz * math.cos(a),
    ]
    doc["output"] = {**doc["output"], "width": side, "height": side}
    return doc


Rows = list[tuple[str, float, float]]
PHASES = ("queued", "load", "upload", "render", "readback", "encode", "qa", "total")


def bench_interactive(
    servers: dict[str, Server], runs: int
) -> tuple[dict[str, Rows], dict[str, dict[str, dict[str, float]]]]:
    """p50 ms of ``POST /v1/render`` (cache=false, PNG) per example on each server, the
    examples and the servers interleaved request by request so the machine's load falls on
    all alike; each row with its ratio to the same server's ``matrix`` p50. Also, per server
    and example, the p50 of each phase of the job's own timings (from its resource)."""
    from renderer import example_scenes

    names = example_scenes.names()
    ms: dict[tuple[str, str], list[float]] = {(lb, name): [] for lb in servers for name in names}
    own: dict[tuple[str, str], list[dict[str, float]]] = {key: [] for key in ms}
    clients = {label: srv.client() for label, srv in servers.items()}
    try:
        for k in range(runs + 3):  # 3 rounds to warm every worker's programs and caches
            for name in names:
                for label, c in clients.items():
                    t0 = time.perf_counter()
                    r = c.post("/v1/render", json=interactive_doc(name, k), params=NO_CACHE)
                    elapsed = (time.perf_counter() - t0) * 1e3
                    assert r.status_code == 200, r.text
                    if k >= 3:
                        ms[label, name].append(elapsed)
                        own[label, name].append(c.get(r.headers["location"]).json()["timings"])
    finally:
        for c in clients.values():
            c.close()
    rows, phases = {}, {}
    for label in servers:
        matrix = statistics.median(ms[label, "matrix"])
        rows[label] = [
            (name, statistics.median(ms[label, name]), statistics.median(ms[label, name]) / matrix)
            for name in names
        ]
        phases[label] = {
            name: {p: statistics.median(t.get(p, 0.0) for t in own[label, name]) for p in PHASES}
            for name in names
        }
    return rows, phases


def print_interactive(
    result: tuple[dict[str, Rows], dict[str, dict[str, dict[str, float]]]],
    runs: int,
    load: tuple[float, float],
) -> None:
    rows, phases = result
    labels = list(rows)
    print(
        f"\nThe interactive path (DESIGN §29): POST /v1/render of one {INTERACTIVE_SIDE}² frame"
        f" of each example (PNG, cache=false, the eye turned 1° a request), p50 of {runs},"
        f" examples{' and servers' if len(labels) > 1 else ''} interleaved, 2 workers each;"
        f" 1-min load {load[0]:.2f} before the run, {load[1]:.2f} after:"
    )
    head = " | ".join(f"{label} p50 ms | {label} × matrix" for label in labels)
    print(f"| example | {head} | target |\n|---{'|---' * 2 * len(labels)}|---|")
    for i, name in enumerate(row[0] for row in rows[labels[0]]):
        cells = " | ".join(f"{rows[lb][i][1]:.1f} | {rows[lb][i][2]:.2f}" for lb in labels)
        print(f"| {name} | {cells} | ≤ {INTERACTIVE_TARGETS.get(name, INTERACTIVE_TARGET):g} |")
    for label in labels:
        print(f"\nWhere {label}'s requests go: p50 ms of each phase of the job's own timings")
        print(f"| example | {' | '.join(PHASES)} |\n|---{'|---' * len(PHASES)}|")
        for name, t in phases[label].items():
            print(f"| {name} | {' | '.join(f'{t[p]:.1f}' for p in PHASES)} |")


def draw_variants() -> list[tuple[str, dict[str, Any]]]:
    """The ``occlusion`` example's frame taken apart (the bench's 512², frame 0), and the
    ``matrix`` example's."""
    import copy

    base = interactive_doc("occlusion", 0)

    def variant(name: str, layer: dict[str, Any], subdivisions: int = 16) -> Any:
        doc = copy.deepcopy(base)
        doc["layers"][0].update(layer)
        doc["mesh"]["subdivisions"] = subdivisions
        return name, doc

    bare = {"occlusion": "none", "falloff": "none", "edge_softness": 0}
    nearest = {**base["layers"][0]["occlusion"], "filter": "nearest"}
    return [
        ("occlusion example (16k-triangle torus, pcf3, falloff, soft edge)", base),
        variant("pcf3 → nearest", {"occlusion": nearest}),
        variant("no occlusion", {"occlusion": "none"}),
        variant("no occlusion, falloff or soft edge", bare),
        variant("the example on a 4k-triangle torus", {}, 8),
        variant("no occlusion, falloff or soft edge, 4k triangles", bare, 8),
        ("matrix example (4k-triangle sphere)", interactive_doc("matrix", 0)),
    ]


def example_draws(runs: int) -> list[tuple[str, float, float, float]]:
    """ms of the frame's draw (4× MSAA, read back) and of the QA mask's, median of ``runs``,
    each in a fresh job as a request has (its depth map drawn before the clock starts), the
    variants interleaved; with the sum's ratio to the ``matrix`` example's."""
    from renderer.gl.context import get_context
    from renderer.gl.draw import JobGL
    from renderer.gl.programs import program_cache
    from renderer.inputs import load_inputs
    from schemas import parse_scene
    from service.routes.render import one_frame

    ctx = get_context()
    variants = draw_variants()
    ms: dict[str, list[tuple[float, float]]] = {name: [] for name, _ in variants}
    for k in range(runs + 2):
        for name, doc in variants:
            scene = one_frame(parse_scene(doc), "png")
            job = JobGL.for_scene(ctx, program_cache(ctx), scene, load_inputs(scene).env)
            try:
                job.finish()
                t0 = time.perf_counter()
                job.draw(0.0)
                job.finish()
                job.read()
                t1 = time.perf_counter()
                job.qa_mask(0.0)
                t2 = time.perf_counter()
            finally:
                job.release()
            if k >= 2:
                ms[name].append(((t1 - t0) * 1e3, (t2 - t1) * 1e3))
    both = {name: statistics.median(a + b for a, b in v) for name, v in ms.items()}
    matrix = both[variants[-1][0]]
    return [
        (name, statistics.median(a for a, _ in v), statistics.median(b for _, b in v),
         both[name] / matrix)
        for name, v in ms.items()
    ]  # fmt: skip


def print_draws(runs: int) -> None:
    load = os.getloadavg()[0]
    rows = example_draws(runs)
    threads = os.environ.get("LP_NUM_THREADS", "all cores")
    print(
        f"The occlusion example's draws taken apart: 512², median of {runs}, interleaved, in"
        f" this process (LP_NUM_THREADS={threads}); 1-min load {load:.2f} before the run:"
    )
    print("| scene | frame ms | QA mask ms | both × matrix |\n|---|---|---|---|")
    for name, frame, qa, ratio in rows:
        print(f"| {name} | {frame:.1f} | {qa:.1f} | {ratio:.2f} |")


def scenes(assets: Path) -> list[tuple[str, dict[str, Any], Any]]:
    """Every scene this benchmark builds, at a small size, by the builders ``main`` uses:
    tests/unit/test_bench_scenes.py validates each, so a builder that rots fails a test."""
    from renderer import example_scenes

    return [
        ("tiny", tiny(1), None),
        ("medium", medium(2), None),
        ("frames", frames_doc(2, 16), None),
        *((f"interactive {n}", interactive_doc(n, 7, 16), None) for n in example_scenes.names()),
        *((f"draws: {name}", doc, None) for name, doc in draw_variants()),
    ]


def isolated(level: int, runs: int = 7) -> dict[str, float]:
    """Render + read-back alone and encode alone (one thread), per 1024² frame, in this
    process with the worker's llvmpipe thread count: the two terms of the bound."""
    from renderer import encode
    from renderer.gl.context import get_context
    from renderer.gl.draw import JobGL
    from renderer.gl.programs import program_cache
    from renderer.inputs import load_inputs
    from schemas import parse_scene

    side = FRAME_SCENE["size"]
    scene = parse_scene({**frames_doc(1), "output": {"width": side, "height": side}})
    inputs = load_inputs(scene)
    ctx = get_context()
    job = JobGL.for_scene(ctx, program_cache(ctx), scene, inputs.env)
    try:
        render, enc = [], []
        with tempfile.TemporaryDirectory() as tmp:
            for k in range(runs + 1):
                t0 = time.perf_counter()
                job.draw(k / 24)
                job.finish()
                frame = job.read()
                t1 = time.perf_counter()
                clean, _ = encode.sanitize(frame)
                encode.write_png(Path(tmp) / "f.png", clean, compression=level)
                t2 = time.perf_counter()
                if k:
                    render.append((t1 - t0) * 1e3)
                    enc.append((t2 - t1) * 1e3)
    finally:
        job.release()
    return {"render_ms": statistics.median(render), "encode_ms": statistics.median(enc)}


def bench_frames(data: Path, frames: int, level: int) -> dict[str, float]:
    srv = Server(data, workers=1, png_compression=level).start()
    doc = frames_doc(frames)
    try:
        with srv.client() as c:
            wait_done(c, post(c, {**doc, "base_color": [1, 1, 1, 0.5]})["id"])
            t0 = time.perf_counter()
            job = wait_done(c, post(c, doc)["id"])
            wall = time.perf_counter() - t0
            assert job["status"] == "succeeded", job
            tm = job["timings"]
            frame_file = c.get(job["links"]["frames"][0]).content
    finally:
        srv.stop()
    env = {**os.environ, "LP_NUM_THREADS": str(CORES)}
    probe = subprocess.run(
        [sys.executable, __file__, "--isolated", str(level)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    iso = json.loads(probe.stdout.strip().splitlines()[-1])
    render, encode = iso["render_ms"], iso["encode_ms"]
    return {
        "render_ms": render,
        "encode_ms": encode,
        "bound_fps": 1e3 / max(render, encode / CORES),
        "shared_bound_fps": 1e3 / (render + encode / CORES),
        "in_job_render_ms": (tm["render"] + tm["readback"]) / frames,
        "in_job_encode_ms": tm["encode"] / frames,
        "fps": frames / wall,
        "png_bytes": len(frame_file),
    }


def bench_keys(root: Path, runs: int) -> list[tuple[str, float, float]]:
    """p50 ms of a read (GET /v1/jobs/{id}) and of a cache-hit submit (POST /v1/jobs: auth,
    rate, quota check, audit) on a server with auth off and one with keys, both running, the
    requests interleaved between them so the machine's load falls on both alike."""
    servers, clients, job_ids = {}, {}, {}
    quotas = {"quota_queued_jobs": 1000, "quota_work_pixels_24h": 10**12}
    doc = tiny(4242)
    try:
        for mode in ("off", "keys"):
            env: dict[str, Any] = {"auth": mode, "rate_per_s": 1e6, "rate_burst": 10**6, **quotas}
            srv = servers[mode] = Server(root / f"keys-{mode}", workers=1, **env).start()
            headers = {}
            if mode == "keys":
                key = create_key(["--data-dir", str(srv.data_dir)], "bench", "jobs:read",
                                 "jobs:write")["key"]  # fmt: skip
                headers = {"Authorization": f"Bearer {key}"}
            c = clients[mode] = srv.client(headers=headers)
            job_ids[mode] = wait_done(c, c.post("/v1/jobs", json=doc).json()["id"])["id"]
        ms: dict[tuple[str, str], list[float]] = {}
        for k in range(runs + 10):  # 10 to warm up, then interleaved
            for mode, c in clients.items():
                t0 = time.perf_counter()
                c.get(f"/v1/jobs/{job_ids[mode]}").raise_for_status()
                t1 = time.perf_counter()
                r = c.post("/v1/jobs", json=doc)
                t2 = time.perf_counter()
                assert r.status_code == 201, r.text
                if k >= 10:
                    ms.setdefault((mode, "read"), []).append((t1 - t0) * 1e3)
                    ms.setdefault((mode, "hit"), []).append((t2 - t1) * 1e3)
    finally:
        for c in clients.values():
            c.close()
        for srv in servers.values():
            srv.stop()
    p50 = {k: statistics.median(v) for k, v in ms.items()}
    return [
        ("GET /v1/jobs/{id}", p50["off", "read"], p50["keys", "read"]),
        ("POST /v1/jobs, a cache hit", p50["off", "hit"], p50["keys", "hit"]),
    ]


def fill_queue(store: Any, tenants: int, jobs: int) -> None:
    """``jobs`` queued jobs over ``tenants`` tenants, round robin. Each timed pick leaves its
    job running, so the pick weighs running counts from the second pick on."""
    for k in range(jobs):
        store.create(
            kind="job", scene="{}", body_hash="b", frames_total=1, formats=["png"],
            texcoords="none", tenant=f"t{k % tenants:03d}",
        )  # fmt: skip


def bench_fair_share(tenants: int = 100, jobs: int = 10_000, picks: int = 200) -> list[Any]:
    """Median µs of one fair-share pick + claim with ``jobs`` queued over ``tenants``."""
    from service.redis_store import RedisJobStore
    from service.store import JobStore

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        sql = JobStore(Path(tmp) / "jobs.sqlite")
        fill_queue(sql, tenants, jobs)
        times = []
        for k in range(picks):
            t0 = time.perf_counter()
            job = sql.claim_next(k % 4)
            times.append((time.perf_counter() - t0) * 1e6)
            assert job is not None
        rows.append(("embedded (SQLite): claim_next", statistics.median(times), pct(times, 0.9)))
        sql.close()
        if REDIS:
            server = RedisServer(Path(tmp) / "redis").start()
            try:
                store = RedisJobStore(server.url)
                fill_queue(store, tenants, jobs)
                times = []
                for k in range(picks):
                    t0 = time.perf_counter()
                    pick = store.next_fair()
                    assert pick is not None
                    store.claim(pick, f"w{k}", time.time() + 60, queued_only=True)
                    times.append((time.perf_counter() - t0) * 1e6)
                rows.append(
                    ("distributed (Redis): next_fair + claim", statistics.median(times),
                     pct(times, 0.9))
                )  # fmt: skip
                store.close()
            finally:
                server.stop()
    return rows


def print_tenants(root: Path, runs: int, out: dict[str, Any]) -> None:
    keys = bench_keys(root, runs)
    print(f"\nWhat API keys cost a request (DESIGN §18), p50 of {runs}, 1 worker, loopback:")
    print("| request | auth off ms | keys ms | keys − off ms |\n|---|---|---|---|")
    for name, off, on in keys:
        print(f"| {name} | {off:.2f} | {on:.2f} | {on - off:+.2f} |")
    out["keys"] = keys
    fair = bench_fair_share()
    print("\nThe fair-share pick with 10,000 queued jobs over 100 tenants (200 picks):")
    print("| store | p50 µs | p90 µs |\n|---|---|---|")
    for name, p50, p90 in fair:
        print(f"| {name} | {p50:.0f} | {p90:.0f} |")
    out["fair_share_us"] = fair


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=12)
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--json", help="also write the figures here")
    ap.add_argument(
        "--latency-only", action="store_true", help="only the tiny-job and cache-hit tables"
    )
    ap.add_argument(
        "--tenants-only", action="store_true", help="only the API-key and fair-share tables"
    )
    ap.add_argument(
        "--interactive-only", action="store_true", help="only the interactive-path table"
    )
    ap.add_argument(
        "--against",
        metavar="CHECKOUT",
        help="the interactive table also for a server run from that checkout (a baseline)",
    )
    ap.add_argument(
        "--draws",
        action="store_true",
        help="only the occlusion example's draws taken apart, in this process (set"
        " LP_NUM_THREADS=1 for a worker's share of 2 cores)",
    )
    ap.add_argument("--isolated", type=int, metavar="LEVEL", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.isolated is not None:
        print(json.dumps(isolated(args.isolated)))
        return
    if args.draws:
        print_draws(args.runs)
        return
    out: dict[str, Any] = {"cores": CORES}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        if args.tenants_only:
            print_tenants(root, args.runs, out)
            return
        srv = Server(root / "latency", workers=2).start()
        try:
            with srv.client() as c:
                gl = c.get("/readyz").json()["workers"][0]["gl_renderer"]
            servers = {"this": srv}
            if args.against:
                base = Server(root / "baseline", workers=2, code=Path(args.against)).start()
                servers = {"baseline": base, "this": srv}
            try:
                before = os.getloadavg()[0]
                out["interactive"] = interactive = bench_interactive(servers, args.runs)
                load = (before, os.getloadavg()[0])
            finally:
                if args.against:
                    base.stop()
            if args.interactive_only:
                print(f"GL: {gl}; {CORES} cores")
                print_interactive(interactive, args.runs, load)
                if args.json:
                    Path(args.json).write_text(json.dumps(out, indent=2))
                return
            lat = bench_latency(srv, args.runs)
            cached = bench_cached(srv, args.runs)
        finally:
            srv.stop()
        print(f"GL: {gl}; {CORES} cores\n")
        print(f"Warm latency of a tiny job (1024 triangles, 256², PNG), median of {args.runs}:")
        print("| path | latency ms | renderer's own ms | overhead ms |\n|---|---|---|---|")
        for name, total, own, over in lat:
            print(f"| {name} | {total:.1f} | {own:.1f} | {over:.1f} |")
        out["latency"] = lat
        print(f"\nAn identical repeated job through POST /v1/jobs, {args.runs} runs (target: a")
        print("cache hit ≤ 5 ms p50):\n| job | p50 ms | p90 ms |\n|---|---|---|")
        print(
            f"| cache hit (201, succeeded at once) | {cached['hit_p50']:.2f} |"
            f" {cached['hit_p90']:.2f} |"
        )
        print(
            f"| rendered (cache=false, to its final event) | {cached['render_p50']:.1f} |"
            f" {cached['render_p90']:.1f} |"
        )
        out["cached"] = cached
        print_interactive(interactive, args.runs, load)
        print_tenants(root, args.runs, out)
        if args.latency_only:
            if args.json:
                Path(args.json).write_text(json.dumps(out, indent=2))
            return

        ready, first, total = bench_startup(root / "startup")
        print("\nStart-up (texgen serve, 2 workers):")
        print("| process start → /readyz 200 | /readyz → first job done | start → first job |")
        print(f"|---|---|---|\n| {ready:.2f} s | {first:.2f} s | {total:.2f} s |")
        out["startup_s"] = {"ready": ready, "first_job_after_ready": first, "total": total}

        single = {"gl_threads": 1, "encode_threads": 1}
        rows = [
            (
                "1 worker, 1 thread (one core)",
                *bench_throughput(root / "t0", 1, args.jobs, **single),
            ),
            ("1 worker, threads = cores", *bench_throughput(root / "t1", 1, args.jobs)),
            ("2 workers, threads = cores / 2", *bench_throughput(root / "t2", 2, args.jobs)),
        ]
        print(
            f"\nThroughput, median of 3 batches of {args.jobs} jobs"
            " (16k triangles, 512², 4 frames PNG + npz):"
        )
        print("| pool | jobs/s | wall s |\n|---|---|---|")
        for name, rate, wall in rows:
            print(f"| {name} | {rate:.2f} | {wall:.1f} |")
        print(
            f"2 workers vs a one-core worker: {rows[2][1] / rows[0][1]:.2f}×;"
            f" vs one worker using every core: {rows[2][1] / rows[1][1]:.2f}×"
        )
        out["throughput"] = {name: rate for name, rate, _ in rows}

        print(f"\n{args.frames}-frame 1024² PNG job (102k triangles, MSAA 4), 1 worker:")
        print(
            "| PNG level | render+readback ms | encode ms | bound fps | shared-CPU bound fps"
            " | job fps (end to end) | of bound | of shared bound | PNG bytes |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        out["frames"] = {}
        for level in (1, 6):
            f = bench_frames(root / f"frames{level}", args.frames, level)
            print(
                f"| {level} | {f['render_ms']:.1f} | {f['encode_ms']:.1f} | {f['bound_fps']:.2f}"
                f" | {f['shared_bound_fps']:.2f} | {f['fps']:.2f}"
                f" | {f['fps'] / f['bound_fps']:.2f} | {f['fps'] / f['shared_bound_fps']:.2f}"
                f" | {f['png_bytes']} |"
            )
            out["frames"][level] = f
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
