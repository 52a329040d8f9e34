"""Threads: the GIL is released while rendering, several Python threads render at once, and
`threads=` caps the engine's pool."""

import gc
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import voxcast
from conftest import thread_count


@pytest.fixture(scope="module")
def volume():
    return voxcast.Volume.synthetic("marschner-lobb", size=(48, 48, 48))


def test_renders_from_several_python_threads_agree(volume):
    scenes = [voxcast.Scene(volume, "marschner-lobb", camera=voxcast.Camera.orbit(azimuth=a), width=40, height=32)
              for a in (0, 45, 90, 135)]
    serial = [np.asarray(s.render(threads=1)) for s in scenes]
    shared = voxcast.Scene(volume, "marschner-lobb", width=40, height=32, shading=True)
    shared_serial = np.asarray(shared.render(threads=2))
    with ThreadPoolExecutor(max_workers=4) as pool:
        parallel = list(pool.map(lambda s: np.asarray(s.render(threads=1)), scenes * 2))
        same = list(pool.map(lambda _: np.asarray(shared.render(threads=2)), range(6)))
    for i, img in enumerate(parallel):
        np.testing.assert_array_equal(img, serial[i % 4])
    for img in same:
        np.testing.assert_array_equal(img, shared_serial)


def test_the_gil_is_released_while_rendering(volume):
    scene = voxcast.Scene(volume, "marschner-lobb", width=256, height=256, step=0.1, shading=True, acceleration="none")
    start = time.perf_counter()
    scene.render(threads=1)
    duration = time.perf_counter() - start
    assert duration > 0.05, "the render is long enough to measure against"
    done = threading.Event()

    def work():
        scene.render(threads=1)
        done.set()

    old = sys.getswitchinterval()
    sys.setswitchinterval(0.001)
    try:
        t = threading.Thread(target=work)
        t.start()
        gaps, last, spins = [], time.perf_counter(), 0
        while not done.is_set():
            now = time.perf_counter()
            gaps.append(now - last)
            last = now
            spins += 1
        t.join()
    finally:
        sys.setswitchinterval(old)
    # Holding the GIL would freeze this loop for the whole render.
    assert max(gaps) < duration / 2, f"the main thread stalled {max(gaps) * 1e3:.0f} ms of a {duration * 1e3:.0f} ms render"
    assert spins > 100


def settled_thread_count(expect=None, timeout=3.0):
    """The thread count once pools being dropped have finished exiting (they end
    asynchronously), or once it equals `expect`."""
    gc.collect()
    deadline = time.monotonic() + timeout
    last = thread_count()
    while time.monotonic() < deadline:
        time.sleep(0.05)
        now = thread_count()
        if (expect is None and now == last) or now == expect:
            return now
        last = now
    return last


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="counts threads in /proc")
@pytest.mark.parametrize("threads", [1, 3])
def test_threads_caps_the_engine_pool(volume, threads):
    scene = voxcast.Scene(volume, "grayscale", width=16, height=16)
    before = settled_thread_count()
    scene.render(threads=threads)
    assert thread_count() - before == threads
    del scene
    assert settled_thread_count(expect=before) == before, "the pool ends with its renderer"


def test_negative_threads_is_an_error(volume):
    with pytest.raises(ValueError, match="threads"):
        voxcast.Scene(volume, width=8, height=8).render(threads=-1)
