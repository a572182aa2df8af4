"""The viewer's web server (hwall_py.view.web), no browser: the page and three.js are served
from this machine, a page that connects gets the whole scene (the meshes once, binary) and then
only what changed, merged when it reads slowly, and the panel's controls call back on the
page's clicks and values."""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
URDF = str(ROOT / "description" / "hwall_rig.urdf")
HOME_RAD = [0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0]


def read_meshes(data: bytes) -> dict:
    """The binary mesh message (web.py's wire format): name -> (vertices (V, 3), faces (F, 3))."""
    n = struct.unpack_from("<I", data)[0]
    header = json.loads(data[4:4 + n])
    base = 4 + n + (-(4 + n)) % 4
    out = {}
    for m in header["meshes"]:
        v = np.frombuffer(data, "<f4", 3 * m["v"][1], base + m["v"][0]).reshape(-1, 3)
        f = np.frombuffer(data, "<u4", 3 * m["f"][1], base + m["f"][0]).reshape(-1, 3)
        out[m["name"]] = (v, f)
    return out


class Page:
    """A websocket client standing in for the page, on its own event loop thread."""

    def __init__(self, url: str):
        self.loop = asyncio.new_event_loop()
        threading.Thread(target=self.loop.run_forever, daemon=True).start()
        self.connection = self._run(self._connect(url.replace("http://", "ws://") + "/ws"))

    def _run(self, coroutine, timeout=10.0):
        return asyncio.run_coroutine_threadsafe(coroutine, self.loop).result(timeout)

    @staticmethod
    async def _connect(url):
        from websockets.asyncio.client import connect

        return await connect(url)

    def recv(self, timeout=10.0, ack=True):
        """The next message; a JSON one is acknowledged as the page does once it has drawn it."""
        message = self._run(asyncio.wait_for(self.connection.recv(), timeout), timeout + 1)
        if isinstance(message, bytes):
            return message
        if ack:
            self.send({"t": "ack"})
        return json.loads(message)

    def send(self, message: dict) -> None:
        self._run(self.connection.send(json.dumps(message)))

    def close(self) -> None:
        self._run(self.connection.close())
        self.loop.call_soon_threadsafe(self.loop.stop)


@pytest.fixture
def scene(tmp_path):
    from hwall_py.view.scene import SessionScene

    s = SessionScene(URDF, port=0, cache_dir=tmp_path / "cache", draw_thread=False)
    yield s
    s.close()


def test_the_page_and_three_js_are_served_here(scene):
    page = urllib.request.urlopen(scene.url + "/").read().decode()
    assert '<script src="/three/three.min.js">' in page and 'src="/viewer.js"' in page
    three = urllib.request.urlopen(scene.url + "/three/three.min.js").read()
    assert b"REVISION" in three and len(three) > 100_000, "Debian's three.js, whole"
    assert b"OrbitControls" in urllib.request.urlopen(scene.url + "/three/OrbitControls.js").read()
    with pytest.raises(urllib.error.HTTPError, match="404"):
        urllib.request.urlopen(scene.url + "/etc/passwd")
    assert scene.url.startswith("http://127.0.0.1:")


def test_a_missing_three_js_is_said_with_the_package(monkeypatch):
    from hwall_py.view import web

    monkeypatch.setitem(web.FILES, "/three/three.min.js", (Path("/nonexistent/three.min.js"), "text/javascript"))
    with pytest.raises(FileNotFoundError, match="libjs-three"):
        web.ViewServer(port=0)


def test_a_taken_port_is_an_os_error(scene):
    from hwall_py.view.web import ViewServer

    with pytest.raises(OSError):
        ViewServer(port=scene.server.get_port())


def test_a_page_gets_the_scene_once_then_only_changes(scene):
    scene.set_joints(HOME_RAD)
    scene.flush()
    page = Page(scene.url)
    try:
        meshes = read_meshes(page.recv())
        assert set(meshes) == set(scene.rig.mesh_nodes), "every rig mesh, once, as binary arrays"
        for name, v, f in zip(scene.rig.mesh_nodes, scene.rig.mesh_vertices, scene.rig.mesh_faces):
            np.testing.assert_array_equal(meshes[name][0], v)
            np.testing.assert_array_equal(meshes[name][1], f)
        whole = page.recv()
        names = {spec["n"] for spec in whole["add"].values()}
        assert set(scene.rig.links) <= names and "/floor" in names
        labels = {c["label"]: c["value"] for c in whole["ctl"].values() if c["kind"] == "text"}
        assert labels["Mode"] == "no status" and labels["Board (m)"].startswith("x ")
        # A moved wrist: one message with that link's pose and the board's text, nothing else.
        time.sleep(0.11)
        q = list(HOME_RAD)
        q[6] = 0.5
        scene.set_joints(q)
        scene.flush()
        change = page.recv()
        wrist = scene._frames[scene.rig.index("iiwa_link_7")]
        assert set(change) == {"pose", "set"}
        assert change["pose"] == {str(wrist.id): pytest.approx([*wrist.position, *wrist.wxyz], abs=1e-5)}
        assert [v["value"][:2] for v in change["set"].values()] == ["x "]
        # Many batches made before the page's writer gets its turn (here: while the test holds
        # the server's table): merged into one message, the latest of each.
        with scene.server._lock:
            for k in range(200):
                q[6] = 0.5 + 0.001 * k
                scene.set_joints(q)
                scene.flush()
        received = []
        while True:
            try:
                received.append(page.recv(timeout=0.5))
            except (asyncio.TimeoutError, TimeoutError):
                break
        assert len(received) == 1, "merged, not queued one message per batch"
        assert received[-1]["pose"][str(wrist.id)][3:] == pytest.approx(list(wrist.wxyz), abs=1e-5)
        # Not acknowledged (the page still drawing): the next batches wait, merged, and go out
        # as one once the page says it has drawn (however long that takes here).
        scene.server.ack_wait_s = 3600.0
        q[6] = 1.0
        scene.set_joints(q)
        scene.flush()
        held = page.recv(ack=False)
        for k in range(20):
            q[6] = 1.1 + 0.01 * k
            scene.set_joints(q)
            scene.flush()
        page.send({"t": "ack"})
        after = page.recv()
        assert held["pose"][str(wrist.id)] != after["pose"][str(wrist.id)]
        assert after["pose"][str(wrist.id)][3:] == pytest.approx(list(wrist.wxyz), abs=1e-5), "the latest"
        with pytest.raises((asyncio.TimeoutError, TimeoutError)):
            page.recv(timeout=0.5)  # and nothing more: the 20 batches were one message
    finally:
        page.close()


def test_the_panels_controls_answer_the_page(scene):
    gui = scene.server.gui
    clicks, values = [], []
    with gui.add_folder("Replay"):
        button = gui.add_button("Play")
        slider = gui.add_slider("Time (s)", min=0.0, max=3.0, step=0.01, initial_value=0.0)
    button.on_click(lambda event: clicks.append(event.client))
    slider.on_update(lambda event: values.append(event.target.value))
    page = Page(scene.url)
    try:
        page.recv()  # the meshes
        whole = page.recv()
        controls = {c["label"]: (int(i), c) for i, c in whole["ctl"].items()}
        assert controls["Play"][1]["folder"] == "Replay" and controls["Time (s)"][1]["max"] == 3.0
        page.send({"t": "click", "id": controls["Play"][0]})
        page.send({"t": "value", "id": controls["Time (s)"][0], "value": 7.5})
        page.send({"t": "value", "id": 99999, "value": 1})  # no such control: ignored
        deadline = time.monotonic() + 10
        while not (clicks and values) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert clicks and clicks[0] is not None, "a click from the page names the page"
        assert values == [3.0], "a value beyond the slider's range is held at its end"
        button.label = "Pause"
        slider.value = 1.25
        scene.flush()
        change = page.recv()
        assert change["set"] == {str(controls["Play"][0]): {"label": "Pause"},
                                 str(controls["Time (s)"][0]): {"value": 1.25}}
    finally:
        page.close()
