"""The playground (DESIGN §16) in headless chromium: it loads cleanly, renders the projector
example, follows a control and a drag, shows the server's pointer next to the control it
names, overlays a layer's valid mask, gives a preset-or-object union (a projector's occlusion
and falloff) a selector and the object's own controls, and its download links answer with the
right types."""

from __future__ import annotations

import hashlib
import json
from typing import Any

import httpx
import pytest

from tests.api.server import Server, wait_for

pytestmark = pytest.mark.gl

FRAME_PIXELS = """
const img = document.getElementById('frame');
if (!img.complete || !img.naturalWidth) return null;
const c = document.createElement('canvas');
c.width = img.naturalWidth; c.height = img.naturalHeight;
const ctx = c.getContext('2d');
ctx.drawImage(img, 0, 0);
return Array.from(ctx.getImageData(0, 0, c.width, c.height).data);
"""


SET_VALUE = """
const el = [...document.querySelectorAll('[name]')].find((e) => e.name === arguments[0]);
el.value = arguments[1];
el.dispatchEvent(new Event('input', {bubbles: true}));
"""


def generation(page: Any) -> int:
    value = page.execute_script("return document.getElementById('frame').dataset.generation")
    return int(value or 0)


def frame_after(page: Any, seen: int, timeout: float = 60) -> tuple[int, list[int]]:
    """Wait for a frame newer than generation ``seen``; its generation and RGBA bytes."""

    def ready() -> tuple[int, list[int]] | None:
        g = generation(page)
        pixels = page.execute_script(FRAME_PIXELS) if g > seen else None
        return (g, pixels) if pixels else None

    got: tuple[int, list[int]] = wait_for(ready, timeout, every=0.1)
    return got


def set_value(page: Any, name: str, value: object) -> None:
    """Type a value into the control named by a JSON pointer, as a user does."""
    page.execute_script(SET_VALUE, name, str(value))


def scene_json(page: Any) -> dict[str, Any]:
    text = page.execute_script("return document.getElementById('scene-json').textContent")
    doc: dict[str, Any] = json.loads(text)
    return doc


def severe(page: Any) -> list[str]:
    return [e["message"] for e in page.get_log("browser") if e["level"] == "SEVERE"]


def test_loads_without_console_errors_and_renders_the_projector_example(page: Any) -> None:
    _, pixels = frame_after(page, 0)
    assert page.find_element("id", "example").get_attribute("value") == "projector"
    scene = scene_json(page)
    assert scene["layers"][0]["effect"] == "projector"
    width = scene["output"]["width"]
    assert page.execute_script("return document.getElementById('frame').naturalWidth") == width
    assert len(set(pixels)) > 16  # a picture, not a blank
    assert severe(page) == []
    assert not page.find_element("id", "key-box").is_displayed()  # auth off: no key field
    assert "authorization" not in page.find_element("id", "curl").text
    report = json.loads(wait_for(lambda: page.find_element("id", "report").text, 30))
    assert report["timings_ms"]["render"] >= 0 and report["qa"][0]["effect"] == "projector"


def test_moving_the_fov_control_yields_a_different_frame(page: Any) -> None:
    first, before = frame_after(page, 0)
    set_value(page, "/layers/0/fov_y_deg", 12)
    _, after = frame_after(page, first)
    assert scene_json(page)["layers"][0]["fov_y_deg"] == 12
    assert hashlib.sha256(bytes(before)).digest() != hashlib.sha256(bytes(after)).digest()


def test_an_out_of_range_value_shows_its_pointer_next_to_the_control(page: Any) -> None:
    frame_after(page, 0)
    set_value(page, "/layers/0/fov_y_deg", 500)
    selector = '.control[data-pointer="/layers/0/fov_y_deg"] .error'

    def message() -> str | None:
        found = page.find_elements("css selector", selector)
        return found[0].text if found else None

    text = wait_for(message, 30, every=0.1)
    assert text.startswith("/layers/0/fov_y_deg:") and "180" in text


def test_dragging_orbits_the_camera_and_the_frame_follows(page: Any) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    first, before = frame_after(page, 0)
    eye = scene_json(page)["camera"]["eye"]
    box = page.find_element("id", "frame-box")
    drag = ActionChains(page).move_to_element(box).click_and_hold().move_by_offset(60, 20)
    drag.release().perform()
    _, after = frame_after(page, first)
    moved = scene_json(page)["camera"]["eye"]
    assert moved != eye
    radius = sum(x * x for x in eye) ** 0.5  # the example looks at the origin
    assert sum(x * x for x in moved) ** 0.5 == pytest.approx(radius, rel=1e-3)
    assert before != after


def test_the_valid_mask_overlay_marks_where_the_projector_is_invalid(page: Any) -> None:
    first, _ = frame_after(page, 0)
    page.find_element("id", "show-mask").click()
    frame_after(page, first)

    def overlay() -> list[int] | None:
        data = page.execute_script(
            "const c = document.getElementById('overlay');"
            "if (!c.width) return null;"
            "return Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data);"
        )
        return data if data and any(data[3::4]) else None

    px = wait_for(overlay, 30, every=0.1)
    red = sum(1 for k in range(0, len(px), 4) if px[k] == 255 and px[k + 3])
    green = sum(1 for k in range(0, len(px), 4) if px[k + 1] == 200 and px[k + 3])
    assert red > 0 and green > 0  # the projector lights part of the mesh, not all of it


def test_download_links_answer_with_their_media_types(page: Any, playground_server: Server) -> None:
    frame_after(page, 0)
    page.find_element("id", "make-files").click()

    def links() -> dict[str, str] | None:
        found = page.find_elements("css selector", "#downloads a")
        return {a.get_attribute("data-kind"): a.get_attribute("href") for a in found} or None

    hrefs = wait_for(links, 60, every=0.2)
    want = {
        "png": "image/png",
        "exr": "image/x-exr",
        "npz": "application/x-npz",
        "glb": "model/gltf-binary",
        "usdz": "model/vnd.usdz+zip",
        "report": "application/json",
    }
    assert set(hrefs) == set(want)
    with httpx.Client(timeout=30) as client:
        for kind, href in hrefs.items():
            r = client.get(href)
            assert r.status_code == 200 and r.headers["content-type"].startswith(want[kind])
            assert r.content


QUAD = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""


def test_an_uploaded_mesh_goes_through_the_assets_api(page: Any, tmp_path: Any) -> None:
    first, before = frame_after(page, 0)
    path = tmp_path / "quad.obj"
    path.write_text(QUAD)
    page.find_element("id", "mesh-file").send_keys(str(path))
    _, after = frame_after(page, first)
    mesh = scene_json(page)["mesh"]
    assert set(mesh) == {"asset"} and len(mesh["asset"]) == 64
    assert after != before and any(after[3::4])  # the quad, drawn
    assert severe(page) == []


def test_an_uploaded_texture_gets_a_name_the_schema_allows(page: Any, tmp_path: Any) -> None:
    """Texture names are bounded (letters, digits, '.', '_', '-'): a file called "my photo
    (1).png" becomes the texture "my_photo__1_", not a 422."""
    from PIL import Image

    first, _ = frame_after(page, 0)
    path = tmp_path / "my photo (1).png"
    Image.new("RGB", (8, 8), (30, 200, 90)).save(path)
    page.find_element("id", "texture-file").send_keys(str(path))
    frame_after(page, first)
    textures = scene_json(page)["textures"]
    assert textures["my_photo__1_"].keys() == {"asset"}
    assert severe(page) == []


def test_dragging_can_move_the_projector_instead(page: Any) -> None:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.support.select import Select

    first, before = frame_after(page, 0)
    Select(page.find_element("id", "drag-target")).select_by_value("0")
    start = scene_json(page)
    box = page.find_element("id", "frame-box")
    ActionChains(page).move_to_element(box).click_and_hold().move_by_offset(
        -80, 0
    ).release().perform()
    _, after = frame_after(page, first)
    moved = scene_json(page)
    assert moved["camera"] == start["camera"]
    assert moved["layers"][0]["eye"] != start["layers"][0]["eye"]
    assert moved["layers"][0]["target"] == start["layers"][0]["target"]
    assert after != before  # the projected image follows


def test_output_and_quality_controls_come_from_their_schemas(page: Any) -> None:
    from selenium.webdriver.support.select import Select

    first, _ = frame_after(page, 0)
    set_value(page, "/output/width", 96)
    g, _ = frame_after(page, first)
    assert page.execute_script("return document.getElementById('frame').naturalWidth") == 96
    quality = Select(page.find_element("css selector", 'select[name="/quality"]'))
    quality.select_by_visible_text("custom…")  # the knobs, from QualityKnobs' schema
    wait_for(lambda: page.find_elements("css selector", 'select[name="/quality/msaa"]'), 10)
    Select(page.find_element("css selector", 'select[name="/quality/msaa"]')).select_by_value("0")
    frame_after(page, g)
    assert scene_json(page)["quality"] == {"msaa": 0}

    def work() -> dict[str, Any] | None:
        text = page.find_element("id", "report").text
        doc = json.loads(text)["work"] if text else {}
        return doc if doc.get("quality", {}).get("msaa") == 0 else None

    assert wait_for(work, 30, every=0.1)["msaa_samples"] == 0


def test_a_nested_object_such_as_the_orbit_gets_its_own_controls(page: Any) -> None:
    first, _ = frame_after(page, 0)
    box = page.find_element("css selector", '.control[data-pointer="/camera/orbit"] input')
    box.click()  # set the orbit: its required frames at their minimum
    wait_for(lambda: page.find_elements("css selector", '[name="/camera/orbit/frames"]'), 10)
    assert scene_json(page)["camera"]["orbit"] == {"frames": 1}
    set_value(page, "/camera/orbit/frames", 12)
    frame_after(page, first)
    assert scene_json(page)["camera"]["orbit"]["frames"] == 12
    assert severe(page) == []


RECORD_RENDERS = """
window.sentScenes = [];
window.sentBase = Number(document.getElementById('frame').dataset.generation || 0);
const fetch0 = window.fetch;
window.fetch = (url, options) => {
  if (String(url).endsWith('/v1/render')) window.sentScenes.push(JSON.parse(options.body));
  return fetch0(url, options);
};
"""

LAST_SENT = """
const frame = document.getElementById('frame');
return [window.sentScenes.length, window.sentScenes.at(-1)?.layers[0],
        Number(frame.dataset.generation || 0) - window.sentBase];
"""


def record_renders(page: Any) -> None:
    """From now on keep each scene the page sends to /v1/render (call with no render due)."""
    page.execute_script(RECORD_RENDERS)


def shown(page: Any, key: str, want: object) -> list[int]:
    """Wait until the last scene sent has layer 0's ``key`` == ``want`` and its frame is the
    one shown (each render sends one request and takes the next generation); its pixels."""

    def ready() -> list[int] | None:
        sent, layer, frames = page.execute_script(LAST_SENT)
        if not (layer and layer.get(key) == want and frames == sent):
            return None
        pixels: list[int] | None = page.execute_script(FRAME_PIXELS)
        return pixels

    pixels: list[int] = wait_for(ready, 60, every=0.1)
    return pixels


def no_error_shown(page: Any) -> bool:
    status = page.find_element("id", "status")
    flagged = "error" in (status.get_attribute("class") or "")
    return not flagged and not page.find_elements("css selector", ".control .error")


def choose(page: Any, pointer: str, label: str) -> None:
    from selenium.webdriver.support.select import Select

    select = Select(page.find_element("css selector", f'select[name="{pointer}"]'))
    select.select_by_visible_text(label)


def controls(page: Any, pointer: str) -> list[Any]:
    found: list[Any] = page.find_elements("css selector", f'[name^="{pointer}/"]')
    return found


def test_occlusion_and_falloff_get_a_preset_selector_and_their_objects_controls(
    page: Any,
) -> None:
    _, plain = frame_after(page, 0)
    record_renders(page)
    layer = '[data-pointer="/layers/0"]'
    assert page.find_elements("css selector", f"{layer} textarea") == []

    choose(page, "/layers/0/occlusion", "depth…")  # the object form: its own controls appear
    shown(page, "occlusion", {"mode": "depth"})
    assert controls(page, "/layers/0/occlusion")
    set_value(page, "/layers/0/occlusion/resolution", 256)
    choose(page, "/layers/0/occlusion/filter", "nearest")
    want = {"mode": "depth", "resolution": 256, "filter": "nearest"}
    shown(page, "occlusion", want)
    assert scene_json(page)["layers"][0]["occlusion"] == want
    assert no_error_shown(page)

    choose(page, "/layers/0/occlusion", "none")  # back to the preset: the controls go
    shown(page, "occlusion", "none")
    assert controls(page, "/layers/0/occlusion") == []

    choose(page, "/layers/0/falloff", "custom…")
    shown(page, "falloff", {"mode": "inverse_square", "range": 1})
    choose(page, "/layers/0/falloff/mode", "linear")
    set_value(page, "/layers/0/falloff/range", 3.5)
    faded = shown(page, "falloff", {"mode": "linear", "range": 3.5})
    assert no_error_shown(page)
    assert faded != plain  # the falloff darkens the projected image
    assert page.find_elements("css selector", f"{layer} textarea") == []
    assert severe(page) == []
