"""The playground (DESIGN §16): the static files beside this module, served at ``/``."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI

PLAYGROUND = Path(__file__).parent


def mount(app: FastAPI) -> None:
    """``GET /``: the playground (DESIGN §16), static files in the package
    (``service/api/playground/``) that talk to the API alone: no CDN, no build step."""
    from fastapi.responses import FileResponse
    from fastapi.staticfiles import StaticFiles

    app.mount("/playground", StaticFiles(directory=PLAYGROUND), name="playground")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(PLAYGROUND / "index.html", media_type="text/html")
