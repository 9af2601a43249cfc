"""Chromium and JupyterLab as the explorer's browser tests and benchmarks drive them.

One home for the launch details, so the suite (tests/geo/test_explore_browser.py)
and the benchmarks (explore_browser.py, explore_notebook.py) measure the same set-up:
Debian's chromium headless with no traffic of its own (this machine has no
network), and a JupyterLab server on a free loopback port with a private
configuration (no news pop-up, no update check, this Python's kernel).
"""

import contextlib
import json
import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
# no host resolves: a page that works here works offline
OFFLINE = "--host-resolver-rules=MAP * ~NOTFOUND"
# ... except the notebook server on 127.0.0.1
LOOPBACK_ONLY = OFFLINE + ", EXCLUDE 127.0.0.1"


@contextlib.contextmanager
def jupyter_lab(root, log=subprocess.DEVNULL, timeout=120.0):
    """Run a JupyterLab server on ``root`` until the block ends; yield ``(base_url, token)``.

    ``log`` takes the server's output (a file object); raises RuntimeError, with
    the log's tail when it is a file, if the server is not up within ``timeout`` s.
    """
    cfg = root / ".cfg"
    (cfg / "labconfig").mkdir(parents=True, exist_ok=True)
    (cfg / "labconfig" / "page_config.json").write_text(json.dumps({"disabledExtensions": {
        "@jupyterlab/apputils-extension:announcements": True}}))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    token = secrets.token_hex(16)
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(cfg), JUPYTER_RUNTIME_DIR=str(root / ".rt"),
               PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--allow-root",
         "--ip=127.0.0.1", f"--port={port}", f"--IdentityProvider.token={token}",
         f"--ServerApp.root_dir={root}",
         "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate", "--LabApp.news_url=",
         "--KernelSpecManager.ensure_native_kernel=True"],
        stdout=log, stderr=subprocess.STDOUT, env=env, cwd=root)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    tail = ""
                    if hasattr(log, "name"):
                        log.flush()
                        tail = Path(log.name).read_text()[-2000:]
                    raise RuntimeError(f"the JupyterLab server did not start\n{tail}") from None
                time.sleep(0.3)
        yield base, token
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()


#: The explorer of the notebook's first cell has drawn its map.
DRAWN = "window.soidExplorers && window.soidExplorers.length && window.soidExplorers[0].drawn()"


def run_first_cell(page, timeout=90_000):
    """Run the open notebook's first cell as a user does; return the time it started.

    Waits for the kernel to be idle (a Shift+Enter before that can be lost),
    presses Shift+Enter on the first cell, and presses again when the front end
    dropped the key (nothing started) or asked which kernel to use (the
    notebook's own is taken).  Returns ``time.perf_counter()`` of the press that
    started the run, once the explorer's map is drawn or after ``timeout`` ms
    spent waiting for it (the caller checks :data:`DRAWN` and says why).
    """
    page.wait_for_selector(".jp-Notebook .jp-Cell .jp-InputArea-editor", timeout=180_000)
    try:
        page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']",
                               timeout=60_000)
    except Exception:  # noqa: BLE001 - an older front end without the indicator
        pass
    started = ("(window.soidExplorers && window.soidExplorers.length) ||"
               " document.querySelector('.jp-Dialog .jp-mod-accept') ||"
               " /\\[(\\*|\\d+)\\]/.test(document.querySelector('.jp-Cell .jp-InputPrompt')"
               "?.textContent || '')")
    at = time.perf_counter()
    for _ in range(4):
        page.locator(".jp-Cell .jp-InputArea-editor").first.click()
        at = time.perf_counter()
        page.keyboard.press("Shift+Enter")
        try:
            page.wait_for_function(started, timeout=20_000)
        except Exception:  # noqa: BLE001 - playwright's timeout: the run did not start
            continue
        try:
            page.wait_for_function(f"({DRAWN}) || document.querySelector('.jp-Dialog "
                                   ".jp-mod-accept')", timeout=timeout)
        except Exception:  # noqa: BLE001 - not drawn in time: the caller says so
            return at
        if not page.locator(".jp-Dialog .jp-mod-accept").count():
            return at
        page.locator(".jp-Dialog .jp-mod-accept").click()
        page.wait_for_timeout(2000)
    return at

