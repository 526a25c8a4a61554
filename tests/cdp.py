"""One headless Chromium session driven over the DevTools protocol, for loading many pages.

:mod:`browser` starts one Chromium per screenshot; a test that opens dozens of pages (one replay
per robot) keeps one browser instead: :class:`Session` starts it with
``--remote-debugging-pipe`` (the protocol's JSON messages on file descriptors 3 and 4,
NUL-separated, no port and no websocket library), opens one tab, and then navigates it to each
page, waits for the page to say it is ready and evaluates JavaScript in it. Every uncaught
exception and every ``console.error`` of a page is collected (:attr:`Page.errors`).
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from browser import FLAGS, require_chromium

#: Longest wait for one protocol answer or one page to become ready [s] (SwiftShader on 2 busy cores).
TIMEOUT = 120.0


@dataclass
class Page:
    """What one page load left behind.

    Attributes:
        ready: The page's ``data-clik-pin-ready`` attribute at the end (``"1"``, ``"error"`` or ``None``).
        errors: Uncaught exceptions and ``console.error`` messages, in order.
        seconds: Wall time from navigation to ready [s].
    """

    ready: str | None
    errors: list[str] = field(default_factory=list)
    seconds: float = 0.0


class Session:
    """One headless Chromium with one tab, network blocked (see :data:`browser.FLAGS`).

    Use as a context manager; the browser is ended (by its own process id) on exit.

    Args:
        size: Window width and height [px]; small pages render fast in SwiftShader.
    """

    def __init__(self, size: tuple[int, int] = (400, 300)) -> None:
        self.size = size
        self._next_id = 0
        self._buffer = b""
        self._events: list[dict[str, Any]] = []

    def __enter__(self) -> Session:
        browser = require_chromium()
        self._profile = tempfile.TemporaryDirectory(prefix="clik-pin-cdp-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def pipes_on_3_and_4() -> None:  # in the child, before exec
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        self._process = subprocess.Popen(
            [browser, *FLAGS, "--remote-debugging-pipe", f"--user-data-dir={self._profile.name}",
             f"--window-size={self.size[0]},{self.size[1]}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=pipes_on_3_and_4, pass_fds=(3, 4),
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self._session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        for domain in ("Runtime", "Page", "Log"):
            self.call(f"{domain}.enable", session=True)
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.call("Browser.close")
        except Exception:  # noqa: BLE001 - ending the process below is enough
            pass
        try:
            self._process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        os.close(self._to_browser)
        os.close(self._from_browser)
        self._profile.cleanup()

    # -- protocol --------------------------------------------------------------------------

    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_browser], [], [], left)[0]:
                raise TimeoutError("chromium did not answer in time")
            chunk = os.read(self._from_browser, 1 << 20)
            if not chunk:
                raise ConnectionError(f"chromium ended (exit code {self._process.poll()})")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, *, session: bool = False, timeout: float = TIMEOUT, **params: Any) -> dict[str, Any]:
        """Send one protocol command and return its result; events that arrive meanwhile are kept."""
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if session:
            message["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            if "method" in reply:
                self._events.append(reply)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript ``expression`` in the tab (JSON-serialisable)."""
        result = self.call("Runtime.evaluate", session=True, expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression[:80]}...: {_exception_text(result['exceptionDetails'])}")
        return result["result"].get("value")

    # -- pages -----------------------------------------------------------------------------

    def open(self, html: Path, fragment: str = "", timeout: float = TIMEOUT) -> Page:
        """Navigate the tab to ``html`` (a file) and wait until its body carries ``data-clik-pin-ready``.

        Args:
            html: The page file.
            fragment: URL fragment, e.g. ``"t=0"`` (a replay page then opens paused, drawing less).
            timeout: Longest wait [s].

        Returns:
            The page's readiness, its errors so far and the time it took.
        """
        self._events.clear()
        start = time.monotonic()
        url = Path(html).resolve().as_uri() + (f"#{fragment}" if fragment else "")
        self.call("Page.navigate", session=True, url=url)
        ready = None
        while time.monotonic() - start < timeout:
            ready = self.evaluate("document.body ? document.body.getAttribute('data-clik-pin-ready') : null")
            if ready is not None and self._loaded_after(start):
                break
            time.sleep(0.1)
        seconds = time.monotonic() - start
        return Page(ready=ready, errors=self._errors(), seconds=seconds)

    def _loaded_after(self, start: float) -> bool:
        return any(e.get("method") == "Page.loadEventFired" for e in self._events)

    def _errors(self) -> list[str]:
        out = []
        for event in self._events:
            method, params = event.get("method"), event.get("params", {})
            if method == "Runtime.exceptionThrown":
                out.append("uncaught: " + _exception_text(params.get("exceptionDetails", {})))
            elif method == "Runtime.consoleAPICalled" and params.get("type") == "error":
                out.append("console.error: " + " ".join(_remote_text(a) for a in params.get("args", [])))
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                out.append("log: " + str(params["entry"].get("text", "")))
        return out


def _remote_text(value: dict[str, Any]) -> str:
    if "value" in value:
        return str(value["value"])
    return str(value.get("description", value.get("type", "?")))


def _exception_text(details: dict[str, Any]) -> str:
    exception = details.get("exception") or {}
    return str(exception.get("description") or details.get("text") or details)
