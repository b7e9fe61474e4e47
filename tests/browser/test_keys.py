"""The playground against a service with API keys (DESIGN §18): a key field appears, a
missing or wrong key and a missing scope are said plainly, and with a key typed in the page
renders, reports, overlays the mask and makes files: every /v1 request carries the key. The
key lives in the tab's sessionStorage alone: not in localStorage, the URL or the page's text."""

from __future__ import annotations

from typing import Any

import pytest

from tests.api.server import wait_for
from tests.browser.conftest import KeysService
from tests.browser.test_playground import frame_after, severe

pytestmark = pytest.mark.gl


def status_text(page: Any) -> str:
    text: str = page.find_element("id", "status").text
    return text


def says(page: Any, words: str) -> str:
    """Wait for the status line to contain ``words``; the whole line."""
    line: str = wait_for(lambda: words in status_text(page) and status_text(page), 60, every=0.1)
    return line


def type_key(page: Any, key: str) -> None:
    field = page.find_element("id", "api-key")
    wait_for(field.is_displayed, 30, every=0.1)  # once /healthz has said "keys"
    field.clear()
    field.send_keys(key)


@pytest.fixture
def keys_page(chrome: Any, keys_service: KeysService) -> Any:
    chrome.get_log("browser")
    chrome.get(keys_service.server.url + "/")
    chrome.execute_script("sessionStorage.clear(); localStorage.clear()")
    chrome.get(keys_service.server.url + "/")  # a tab that has no key yet
    return chrome


def test_without_a_key_the_preview_says_so_and_with_one_it_renders(
    keys_page: Any, keys_service: KeysService
) -> None:
    page, key = keys_page, keys_service.key
    field = page.find_element("id", "api-key")
    wait_for(field.is_displayed, 30, every=0.1)
    assert field.get_attribute("type") == "password"
    says(page, "the key is missing or not valid")
    assert page.execute_script("return document.getElementById('frame').dataset.generation") in (
        None,
        "",
    )

    type_key(page, "tg_nobody_" + "x" * 43)  # well formed, but no such key
    says(page, "the key is missing or not valid")

    type_key(page, key)
    frame_after(page, 0)
    wait_for(lambda: status_text(page) == "", 30, every=0.1)
    assert wait_for(lambda: page.find_element("id", "report").text, 30)  # GET /v1/jobs/{id}
    assert page.execute_script("return sessionStorage.getItem('texgen.key')") == key
    assert key not in page.execute_script("return JSON.stringify({...localStorage})")
    assert key not in page.current_url
    assert key not in page.execute_script("return document.body.innerText")
    assert "$TEXGEN_KEY" in page.find_element("id", "curl").text

    page.get_log("browser")  # the 401s above were logged; from here on, none
    page.refresh()  # the same tab keeps its key
    frame_after(page, 0)
    assert page.find_element("id", "api-key").get_attribute("value") == key
    assert severe(page) == []


def test_a_key_without_the_scope_is_told_which_scope(
    keys_page: Any, keys_service: KeysService
) -> None:
    type_key(keys_page, keys_service.read_only)
    line = says(keys_page, "the key may not do this")
    assert "jobs:write" in line  # the service's detail names the scope


RECORD_CALLS = """
window.calls = [];
const fetch0 = window.fetch;
window.fetch = (url, options = {}) => {
  window.calls.push([String(url), new Headers(options.headers).get('authorization')]);
  return fetch0(url, options);
};
"""


def test_with_a_key_every_request_carries_it_masks_and_files_included(
    keys_page: Any, keys_service: KeysService
) -> None:
    page = keys_page
    type_key(page, keys_service.key)
    first, _ = frame_after(page, 0)
    page.execute_script(RECORD_CALLS)
    page.find_element("id", "show-mask").click()  # the mask: fetched as a blob with the key
    frame_after(page, first)

    def overlay() -> bool:
        drawn: bool = page.execute_script(
            "const c = document.getElementById('overlay');"
            "if (!c.width) return false;"
            "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
            "return d.some((v, k) => k % 4 === 3 && v > 0);"
        )
        return drawn

    wait_for(overlay, 30, every=0.1)
    page.find_element("id", "make-files").click()  # POST /v1/jobs, then polled with the key
    links = wait_for(lambda: page.find_elements("css selector", "#downloads a"), 60, every=0.2)
    png = next(a for a in links if a.get_attribute("data-kind") == "png")
    href = png.get_attribute("href")
    png.click()  # a plain link would go without the key: the page fetches it instead

    def fetched() -> list[list[str | None]] | None:
        calls: list[list[str | None]] = page.execute_script("return window.calls")
        return calls if any(href.endswith(str(url)) for url, _ in calls) else None

    calls = wait_for(fetched, 30, every=0.1)
    kinds = {url.split("/")[2] for url, _ in calls if url and url.startswith("/v1/")}
    assert {"render", "jobs"} <= kinds
    bearer = f"Bearer {keys_service.key}"
    assert [url for url, auth in calls if auth != bearer] == []  # every one of them
    assert "error" not in (page.find_element("id", "status").get_attribute("class") or "")
