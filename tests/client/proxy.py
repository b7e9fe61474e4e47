"""A loopback HTTP proxy in front of the service that breaks event streams the way proxies
do: ``cut`` passes one event of each stream and then closes it; ``refuse`` answers every
stream with a 502. Everything else it forwards whole. It records each stream request's
``Last-Event-ID``."""

from __future__ import annotations

import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import httpx

FORWARD = ("authorization", "accept", "last-event-id", "if-none-match")


class Proxy:
    def __init__(self, upstream: str, mode: str) -> None:
        self.upstream, self.mode = upstream, mode
        self.streams: list[str | None] = []  # Last-Event-ID of each stream request
        self.polls = 0  # GETs of a job (not its events)
        self.server = ThreadingHTTPServer(("127.0.0.1", 0), self._handler())
        self.server.daemon_threads = True
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()

    def _handler(self) -> type[BaseHTTPRequestHandler]:
        outer = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.0"  # the end of a body is the connection's close

            def do_GET(self) -> None:
                headers = {k: v for k, v in self.headers.items() if k.lower() in FORWARD}
                url = outer.upstream + self.path
                if self.path.endswith("/events"):
                    outer.streams.append(self.headers.get("last-event-id"))
                    if outer.mode == "refuse":
                        self.send_response(502)
                        self.send_header("content-type", "text/plain")
                        self.end_headers()
                        self.wfile.write(b"bad gateway")
                        return
                    self._one_event(url, headers)
                    return
                outer.polls += 1
                r = httpx.get(url, headers=headers, timeout=30)
                self.send_response(r.status_code)
                for name in ("content-type", "etag", "retry-after", "ratelimit"):
                    if name in r.headers:
                        self.send_header(name, r.headers[name])
                self.end_headers()
                self.wfile.write(r.content)

            def _one_event(self, url: str, headers: dict[str, str]) -> None:
                with httpx.stream("GET", url, headers=headers, timeout=30) as r:
                    self.send_response(r.status_code)
                    for name in ("content-type", "retry-after", "ratelimit"):
                        if name in r.headers:
                            self.send_header(name, r.headers[name])
                    self.end_headers()
                    data = False
                    for line in r.iter_lines():
                        self.wfile.write(line.encode() + b"\n")
                        data = data or line.startswith("data:")
                        if data and not line:
                            return  # one whole event, then the connection drops

            def log_message(self, *args: Any) -> None:
                pass

        return Handler
