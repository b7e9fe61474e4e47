"""Contract: /v1/sweeps against the real app and its worker pool — one job per combination,
the sweep's state from its cells', a contact sheet with one labelled cell per combination,
and 4xx naming the request's field."""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import pytest
from PIL import Image

from renderer import sheet
from tests.api.conftest import scene
from tests.api.server import Server, wait_for

pytestmark = pytest.mark.gl

VARY = [
    {"pointer": "/layers/0/rotate_deg", "values": [0, 45]},
    {"pointer": "/layers/0/combine", "values": ["modulate", "mix", "add"]},
]


def sweep_doc(**over: Any) -> dict[str, Any]:
    base = scene(frames={"times": [0.0]}, base_color=[0.3, 0.3, 0.3, 1.0])
    base["output"] = {"width": 32, "height": 24, "formats": ["exr"], "texcoords": "none"}
    return {"scene": base, "vary": VARY, **over}


def done(c: Any, sweep_id: str) -> dict[str, Any]:
    def finished() -> dict[str, Any] | None:
        body: dict[str, Any] = c.get(f"/v1/sweeps/{sweep_id}").json()
        return body if body["status"] in ("succeeded", "failed", "expired") else None

    result: dict[str, Any] = wait_for(finished, 120, every=0.2)
    return result


def test_a_sweep_runs_one_job_per_combination_and_makes_its_sheet(server: Server) -> None:
    with server.client() as c:
        r = c.post("/v1/sweeps", json=sweep_doc())
        assert r.status_code == 201, r.text
        made = r.json()
        assert r.headers["location"] == f"/v1/sweeps/{made['id']}"
        assert made["columns"] == 3 and len(made["cells"]) == 6
        assert made["links"]["sheet"] is None or made["status"] == "succeeded"
        body = done(c, made["id"])
        assert body["status"] == "succeeded", body
        cells = body["cells"]
        # the last pointer varies fastest; each cell is its own job, with PNG frames added
        assert [[v["value"] for v in cell["values"]] for cell in cells] == [
            [a, b] for a in (0, 45) for b in ("modulate", "mix", "add")
        ]
        assert len({cell["job"]["id"] for cell in cells}) == 6
        assert cells[4]["label"] == 'rotate_deg=45, combine="mix"'
        frames = []
        for cell in cells:
            links = cell["job"]["links"]["frames"]
            assert any(u.endswith(".png") for u in links) and any(u.endswith(".exr") for u in links)
            png = c.get(next(u for u in links if u.endswith(".png"))).content
            with Image.open(io.BytesIO(png)) as im:
                frames.append(im.convert("RGBA"))
        assert len({f.tobytes() for f in frames}) == 6  # every combination renders differently
        r = c.get(body["links"]["sheet"])
        assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    with Image.open(io.BytesIO(r.content)) as im:
        got = np.asarray(im.convert("RGBA"))
    tile = (32, 24)
    w = sheet.PAD + 3 * (tile[0] + sheet.PAD)
    h = sheet.PAD + 2 * (tile[1] + sheet.LABEL_H + sheet.PAD)
    assert got.shape == (h, w, 4)
    for k, frame in enumerate(frames):
        left, top, right, bottom = sheet.cell_box(k, 3, tile)
        want = Image.new("RGBA", tile, sheet.BACKGROUND)
        want.alpha_composite(frame)
        assert np.array_equal(got[top:bottom, left:right], np.asarray(want)), k
        label = got[bottom : bottom + sheet.LABEL_H, left:right, 0]
        assert (label > 128).sum() > 20, f"cell {k} has no label"


def test_sweep_errors_name_the_requests_field(server: Server) -> None:
    with server.client() as c:
        strength = "/layers/0/strength"
        cases = [
            (sweep_doc(vary=[{"pointer": "/layers/3/strength", "values": [1]}]), "/vary/0/pointer"),
            (sweep_doc(vary=[{"pointer": strength, "values": [1, 99]}]), "/vary/0/values/1"),
            (sweep_doc(vary=[{"pointer": strength, "values": list(range(65))}]), "/vary/0/values"),
            (sweep_doc(vary=[{"pointer": strength, "values": list(range(9))}] * 2), "/vary"),
            (
                {"scene": {"layers": []}, "vary": [{"pointer": "/layers", "values": [[]]}]},
                "/scene/mesh",
            ),
            ({"vary": VARY}, "/scene"),
        ]
        for doc, where in cases:
            r = c.post("/v1/sweeps", json=doc)
            assert r.status_code == 422, (where, r.text)
            pointers = [e["pointer"] for e in r.json()["errors"]]
            assert where in pointers, (where, r.json())
        assert c.get("/v1/sweeps/nope").status_code == 404
        assert c.get("/v1/sweeps/nope/sheet.png").status_code == 404
        r = c.post("/v1/sweeps", content=b"{}", headers={"content-type": "text/plain"})
        assert r.status_code == 415


def test_a_default_can_be_varied(server: Server) -> None:
    """A valid scene is expanded in its canonical form: a field it leaves at its default
    (here the layer's strength) is a pointer the sweep can vary."""
    doc = sweep_doc(vary=[{"pointer": "/layers/0/strength", "values": [0.25, 1.0]}])
    with server.client() as c:
        r = c.post("/v1/sweeps", json=doc)
        assert r.status_code == 201, r.text
        assert done(c, r.json()["id"])["status"] == "succeeded"
