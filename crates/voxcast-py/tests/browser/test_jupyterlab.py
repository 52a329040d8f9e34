"""The widget in a real JupyterLab: `jupyter lab` headless on a free localhost port with a
token, a notebook cell runs `scene.show()` on the demo volume, a drag in the widget (headless
Chromium: Debian's `chromium`, driven by Playwright) changes the frame, and the kernel's
`viewer.scene` has the page's camera.

Run by scripts/test-python with the rest of the suite. Without Chromium ($CHROMIUM, default
/usr/bin/chromium) it skips, unless VOXCAST_VIEWER_TESTS=require (CI), which fails.
VOXCAST_JUPYTER_SCREENSHOT=PATH saves a screenshot of the notebook with the widget."""

import json
import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
]
CELLS = [
    "import voxcast\nscene = voxcast.Scene.demo()\nscene.width = scene.height = 320\nviewer = scene.show()\nviewer",
    "import json\nprint('CAMERA', json.dumps(viewer.scene.to_dict()['camera']))",
    "viewer.scene.camera = voxcast.Camera.orbit(azimuth=90, elevation=5)",
]

if not os.path.exists(CHROMIUM):
    if os.environ.get("VOXCAST_VIEWER_TESTS") == "require":
        raise RuntimeError(f"VOXCAST_VIEWER_TESTS=require but no Chromium at {CHROMIUM} (apt-get install chromium)")
    pytest.skip(f"no Chromium at {CHROMIUM}: the JupyterLab test skips (apt-get install chromium)", allow_module_level=True)
pytest.importorskip("jupyterlab", reason="the JupyterLab test needs jupyterlab")
pytest.importorskip("anywidget", reason="the JupyterLab test needs anywidget")
sync_api = pytest.importorskip("playwright.sync_api", reason="the JupyterLab test needs playwright")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """`jupyter lab` in a folder of its own (configuration, data, workspaces there too) with
    the notebook; yields (base URL, token)."""
    root = tmp_path_factory.mktemp("lab")
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(c) for c in CELLS]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, root / "widget.ipynb")
    port, token = free_port(), secrets.token_hex(16)
    env = dict(os.environ)
    for var, sub in [("JUPYTER_CONFIG_DIR", "config"), ("JUPYTER_RUNTIME_DIR", "runtime"),
                     ("JUPYTERLAB_WORKSPACES_DIR", "workspaces"), ("JUPYTERLAB_SETTINGS_DIR", "settings")]:
        (root / sub).mkdir()
        env[var] = str(root / sub)
    log = open(root / "lab.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyter", "lab", "--no-browser", f"--port={port}", "--ip=127.0.0.1",
         "--ServerApp.port_retries=0", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
         *(["--allow-root"] if os.geteuid() == 0 else [])],
        cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        end = time.monotonic() + 90
        while True:
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > end:
                    raise RuntimeError(f"jupyter lab did not start:\n{(root / 'lab.log').read_text()}")
                time.sleep(0.5)
        yield base, token
    finally:
        proc.terminate()
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


def wait_for_idle_kernel(base, token, timeout=90):
    """Until the notebook's kernel is started and idle (the server's sessions API)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with urllib.request.urlopen(f"{base}/api/sessions?token={token}", timeout=5) as r:
            sessions = json.load(r)
        if any(s.get("kernel", {}).get("execution_state") == "idle" for s in sessions):
            return
        time.sleep(0.5)
    raise AssertionError("the notebook's kernel did not start")


def run_cell(page, index):
    page.locator(".jp-Notebook .jp-Cell").nth(index).locator(".jp-InputArea-editor").click()
    page.keyboard.press("Shift+Enter")


FINAL = "() => { const r = document.querySelector('.voxcast-viewer'); return r && r.voxcast && r.voxcast.lastFinal ? r.voxcast.lastFinal.id : null; }"
PNG = "() => Array.from(document.querySelector('.voxcast-viewer').voxcast.lastFinal.png).join(',')"


def test_a_drag_in_the_widget_turns_the_view_and_the_kernel_scene(lab):
    base, token = lab
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.goto(f"{base}/lab/tree/widget.ipynb?token={token}")
            page.wait_for_selector(".jp-Notebook .jp-Cell .jp-InputArea-editor", timeout=90_000)
            # Room for the widget: the file browser folded away (its tab toggles it).
            page.locator(".jp-SideBar.jp-mod-left [data-id='filebrowser']").click()
            wait_for_idle_kernel(base, token)
            run_cell(page, 0)
            page.wait_for_function(FINAL, timeout=120_000)
            first_id = page.evaluate(FINAL)
            first_png = page.evaluate(PNG)
            start_az = page.evaluate("() => document.querySelector('.voxcast-viewer').voxcast.state().camera.azimuth")
            view = page.locator(".voxcast-viewer #view")
            box = view.bounding_box()
            x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            page.mouse.move(x, y)
            page.mouse.down()
            for i in range(1, 11):
                page.mouse.move(x + 12 * i, y + 3 * i)
                page.wait_for_timeout(30)
            page.mouse.up()
            page.wait_for_function(
                f"() => {{ const v = document.querySelector('.voxcast-viewer').voxcast; return v.idle() && v.lastFinal.id > {first_id}; }}",
                timeout=60_000,
            )
            assert page.evaluate(PNG) != first_png, "the frame did not change after the drag"
            camera = page.evaluate("() => document.querySelector('.voxcast-viewer').voxcast.state().camera")
            assert camera["azimuth"] != start_az
            if os.environ.get("VOXCAST_JUPYTER_SCREENSHOT"):
                # JupyterLab's toasts (its news question) would cover the panel.
                page.add_style_tag(content=".Toastify, .jp-toast-container { display: none !important; }")
                page.locator(".jp-Notebook .jp-Cell").first.scroll_into_view_if_needed()
                page.screenshot(path=os.environ["VOXCAST_JUPYTER_SCREENSHOT"])
            # The kernel's scene has the page's camera once the settled view reached it.
            deadline = time.monotonic() + 30
            while True:
                run_cell(page, 1)
                out = page.locator(".jp-Notebook .jp-Cell").nth(1).locator(".jp-OutputArea-output")
                out.first.wait_for(timeout=30_000)
                page.wait_for_function(
                    "() => { const o = document.querySelectorAll('.jp-Notebook .jp-Cell')[1].querySelector('.jp-OutputArea-output'); return o && o.textContent.includes('CAMERA'); }",
                    timeout=30_000,
                )
                text = out.first.text_content()
                kernel_camera = json.loads(text.split("CAMERA", 1)[1].strip())
                if kernel_camera["azimuth"] == pytest.approx(camera["azimuth"]) or time.monotonic() > deadline:
                    break
                page.wait_for_timeout(500)
            assert kernel_camera["azimuth"] == pytest.approx(camera["azimuth"])
            assert kernel_camera["elevation"] == pytest.approx(camera["elevation"])
            # And the other way: a cell sets the camera, the widget's view follows.
            run_cell(page, 2)
            page.wait_for_function(
                "() => { const r = document.querySelector('.voxcast-viewer'); const v = r && r.voxcast;"
                f" return v && v.lastFinal && v.lastFinal.id > 0 && v.state().camera.azimuth === 90 && v.idle(); }}",
                timeout=60_000,
            )
            assert page.locator(".voxcast-viewer").count() == 1
        finally:
            browser.close()
