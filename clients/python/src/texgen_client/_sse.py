"""Server-Sent Events, parsed from a response's lines (the WHATWG rules the service uses:
``event``, ``data`` (joined by newlines), ``id``; comments and pings start with ``:``)."""

from __future__ import annotations

import json

from texgen_client.models import Event


class Parser:
    def __init__(self) -> None:
        self.event = ""
        self.data: list[str] = []
        self.id: str | None = None

    def feed(self, line: str) -> Event | None:
        """One line (without its end); the event a blank line completes, else None."""
        line = line.rstrip("\r")
        if not line:
            return self._dispatch()
        if line.startswith(":"):
            return None
        name, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if name == "event":
            self.event = value
        elif name == "data":
            self.data.append(value)
        elif name == "id":
            self.id = value
        return None

    def _dispatch(self) -> Event | None:
        if not self.data:
            self.event = ""
            return None
        text = "\n".join(self.data)
        try:
            parsed = json.loads(text)
        except ValueError:
            parsed = {"text": text}
        data: dict[str, object] = parsed if isinstance(parsed, dict) else {"value": parsed}
        out = Event(self.event or "message", data, self.id)
        self.event, self.data = "", []
        return out
