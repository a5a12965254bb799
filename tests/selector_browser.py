"""Shared by the selector's end-to-end tests and its benchmark: find the system's Chromium,
serve a session on a free port in a thread, open the page in headless Chromium (Playwright)."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import threading

#: WebGL2 in headless Chromium without a GPU.
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def chromium_binary() -> str | None:
    """The real Chromium binary: ``TOPOSLICE_CHROMIUM``, else the one Debian's ``chromium``
    package installs (``/usr/bin/chromium`` is a shell wrapper), else None."""
    env = os.environ.get("TOPOSLICE_CHROMIUM")
    if env:
        return env if os.access(env, os.X_OK) else None
    try:
        files = subprocess.run(["dpkg", "-L", "chromium"], capture_output=True, text=True, timeout=20).stdout.split()
    except (OSError, subprocess.SubprocessError):
        files = []
    for f in files:
        if f.endswith("/chromium") and "/lib/" in f and os.path.isfile(f) and os.access(f, os.X_OK):
            return f
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            real = os.path.realpath(p)
            with open(real, "rb") as fh:  # a script wrapper would not take Playwright's pipes
                if fh.read(2) != b"#!":
                    return real
    return None


@contextlib.contextmanager
def served(session, token: str = "e2e-token"):
    """Serve ``session`` on 127.0.0.1 in a thread; yields the page's address (with the token)."""
    from toposlice.web.server import serve

    box, ready = {}, threading.Event()

    def on_ready(server):
        box["server"] = server
        ready.set()

    th = threading.Thread(target=serve, args=(session,), daemon=True,
                          kwargs=dict(open_browser=False, token=token, announce=lambda line: box.setdefault("line", line),
                                      ready=on_ready))
    th.start()
    if not ready.wait(60):
        raise RuntimeError("the selector did not start")
    try:
        yield box["line"].split(": ", 1)[1]
    finally:
        box["server"].should_exit = True
        th.join(20)


@contextlib.contextmanager
def browser():
    """A headless Chromium (Playwright), or RuntimeError saying why there is none."""
    from playwright.sync_api import sync_playwright

    exe = chromium_binary()
    if exe is None:
        raise RuntimeError("no Chromium found (apt-get install chromium, or set TOPOSLICE_CHROMIUM)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


def wait_ready(page, timeout_ms: int = 60000) -> None:
    """Until the page has drawn its first 3D frame."""
    page.wait_for_function("() => window.__toposlice && window.__toposlice.ready", timeout=timeout_ms)


def wait_updates(page, n: int, timeout_ms: int = 60000) -> None:
    """Until the page has drawn ``n`` surfaces after a change."""
    page.wait_for_function("(n) => window.__toposlice.updates.length >= n", arg=n, timeout=timeout_ms)
