"""A webhook receiver for tests and benchmarks: a real HTTP server on a loopback address
(127.0.0.1 or ::1 — never another) that records every request and answers as told.

``answers`` is a queue of what the next requests get: a status code, ``"hang"`` (no answer
until the receiver stops) or ``"redirect"`` (302 to ``/moved``); once empty, ``default``."""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

Answer = int | str


@dataclass(frozen=True)
class Received:
    path: str
    headers: dict[str, str]
    body: bytes
    at: float


class Receiver:
    def __init__(self, host: str = "127.0.0.1", default: int = 200) -> None:
        assert host in ("127.0.0.1", "::1"), "tests talk to loopback only"
        self.host, self.default = host, default
        self.answers: list[Answer] = []
        self.got: list[Received] = []
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.server: ThreadingHTTPServer | None = None
        self.port = 0

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/hook"

    def start(self, port: int = 0) -> Receiver:
        outer = self
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET

        class Server(ThreadingHTTPServer):
            address_family = family
            daemon_threads = True
            allow_reuse_address = True

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_POST(self) -> None:
                n = int(self.headers.get("content-length") or 0)
                body = self.rfile.read(n)
                outer.record(Received(self.path, dict(self.headers), body, time.time()))
                answer = outer.next_answer()
                if answer == "hang":
                    outer.stopping.wait(120)
                    return
                code = 302 if answer == "redirect" else int(answer)
                self.send_response(code)
                if answer == "redirect":
                    self.send_header("Location", "/moved")
                reply = b"received" if code < 300 else b"not now " * 1024  # 8 KiB: read to 4
                self.send_header("Content-Length", str(len(reply)))
                self.end_headers()
                self.wfile.write(reply)

            def do_GET(self) -> None:  # a followed redirect would arrive as this
                outer.record(Received(self.path, dict(self.headers), b"", time.time()))
                self.send_response(200)
                self.send_header("Content-Length", "0")
                self.end_headers()

            def log_message(self, *args: Any) -> None:
                pass

        self.server = Server((self.host, port), Handler)
        self.port = int(self.server.server_address[1])
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        return self

    def record(self, item: Received) -> None:
        with self.lock:
            self.got.append(item)

    def next_answer(self) -> Answer:
        with self.lock:
            return self.answers.pop(0) if self.answers else self.default

    def received(self, path: str = "/hook") -> list[Received]:
        with self.lock:
            return [g for g in self.got if g.path == path]

    def stop(self) -> None:
        self.stopping.set()
        if self.server is not None:
            self.server.shutdown()
            self.server.server_close()
            self.server = None
