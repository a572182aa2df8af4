"""The viewer's web server: one port serving the page (hwall_py/view/page/), Debian's three.js
(libjs-three, served from this machine: nothing is fetched at run time) and the websocket that
carries the scene to every open page (docs/viewer.md, "How a message reaches the page").

The scene is a table of named nodes ("/rig/visual/.../board_link", "/target/wall", ...): a
name's parent is the name without its last part, as in a file path. Each node holds a pose in
its parent (position, wxyz), a visibility and at most one drawable (a mesh of triangles, a box,
a sphere, a cylinder, points). The server keeps the table; a page that connects gets it whole
(the meshes once, as binary arrays, then the rest as one JSON message); after that it gets only
what changed, one message per batch (`with server.atomic():`), the nodes referred to by number.
A page acknowledges each JSON message once it has drawn it (or at once when there was nothing
to draw); until then, or ACK_WAIT_S at most, the batches made meanwhile are merged (the latest
value of each) and sent as one: a page that draws 3 frames a second gets about 3 messages a
second, not 60, and never a growing queue.

Wire format, server -> page:
  binary   uint32 (little-endian) n, n bytes of JSON {"meshes": [{"id", "name", "c": rgb 0-255,
           "o": opacity, "v": [byte offset, vertex count], "f": [byte offset, face count]}]},
           zero padding to a multiple of 4, then the float32 vertices (x, y, z) and uint32
           faces they point at (offsets from the end of the padding)
  text     JSON {"add": {id: {"n": name, "k": kind, ...geometry}}, "pose": {id: [x, y, z, qw, qx,
           qy, qz]}, "vis": {id: bool}, "ctl": {id: control}, "set": {id: {"value"|"label": ..}}}
           (keys absent when empty)
page -> server: JSON {"t": "ack"} (the last JSON message is drawn), {"t": "click", "id": id}
           or {"t": "value", "id": id, "value": v}.

The panel (server.gui) mimics the few calls of viser's GUI that the viewer uses (add_text,
add_button, add_slider, add_dropdown, add_folder; handles with .value, .label, .on_click,
.on_update), so the replay's controls are written once against either.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import math
import os
import struct
import sys
import threading
import types
from pathlib import Path

import numpy as np

PAGE_DIR = Path(__file__).resolve().parent / "page"
THREE_DIR = Path(os.environ.get("HWALL_THREE_DIR", "/usr/share/javascript/three"))
# url path -> (file, content type)
FILES = {
    "/": (PAGE_DIR / "index.html", "text/html; charset=utf-8"),
    "/viewer.js": (PAGE_DIR / "viewer.js", "text/javascript; charset=utf-8"),
    "/three/three.min.js": (THREE_DIR / "build" / "three.min.js", "text/javascript; charset=utf-8"),
    "/three/OrbitControls.js": (THREE_DIR / "examples" / "js" / "controls" / "OrbitControls.js",
                                "text/javascript; charset=utf-8"),
}
WS_PATH = "/ws"
DIGITS = 5  # poses are sent rounded to 10 um and 1e-5 of a quaternion
ACK_WAIT_S = 1.0  # a page that does not acknowledge (busy, or of another version) still gets news this often


def _rounded(values) -> list[float]:
    return [round(float(v), DIGITS) for v in values]


class Node:
    """A scene node: set .position, .wxyz, .visible (sent with the next batch)."""

    def __init__(self, server: "ViewServer", node_id: int, name: str, position, wxyz, visible: bool):
        self._server, self.id, self.name = server, node_id, name
        self._position, self._wxyz, self._visible = tuple(position), tuple(wxyz), bool(visible)

    @property
    def position(self) -> tuple:
        return self._position

    @position.setter
    def position(self, value) -> None:
        self._position = tuple(float(v) for v in value)
        self._server._pose(self)

    @property
    def wxyz(self) -> tuple:
        return self._wxyz

    @wxyz.setter
    def wxyz(self, value) -> None:
        self._wxyz = tuple(float(v) for v in value)
        self._server._pose(self)

    @property
    def visible(self) -> bool:
        return self._visible

    @visible.setter
    def visible(self, value) -> None:
        self._visible = bool(value)
        self._server._op("vis", self.id, self._visible)


class _Control:
    def __init__(self, panel: "Panel", control_id: int, spec: dict):
        self._panel, self.id, self._spec = panel, control_id, spec
        self._callbacks = []

    def _set(self, key: str, value) -> None:
        self._spec[key] = value
        self._panel._server._op("set", self.id, {key: value}, merge=True)

    def on_update(self, callback):
        """callback(event) when the page changes the value (event.client: the page's number,
        event.target: this control). The server's own changes call nothing."""
        self._callbacks.append(callback)
        return callback

    def _from_page(self, client: int, message: dict) -> None:
        if message.get("t") == "value" and "value" in self._spec:
            self._spec["value"] = self._coerce(message.get("value"))
        for callback in list(self._callbacks):
            callback(types.SimpleNamespace(client=client, target=self))

    def _coerce(self, value):
        return value


class TextHandle(_Control):
    @property
    def value(self) -> str:
        return self._spec["value"]

    @value.setter
    def value(self, value: str) -> None:
        self._set("value", str(value))


class ButtonHandle(_Control):
    @property
    def label(self) -> str:
        return self._spec["label"]

    @label.setter
    def label(self, value: str) -> None:
        self._set("label", str(value))

    on_click = _Control.on_update


class SliderHandle(_Control):
    @property
    def value(self) -> float:
        return self._spec["value"]

    @value.setter
    def value(self, value: float) -> None:
        self._set("value", self._coerce(value))

    def _coerce(self, value):
        v = float(value)
        if not math.isfinite(v):
            return self._spec.get("value", self._spec["min"])
        return min(max(v, self._spec["min"]), self._spec["max"])


class DropdownHandle(_Control):
    @property
    def value(self) -> str:
        return self._spec["value"]

    @value.setter
    def value(self, value: str) -> None:
        self._set("value", self._coerce(value))

    def _coerce(self, value):
        value = str(value)
        return value if value in self._spec["options"] else self._spec["value"]


class Panel:
    """The page's side panel: rows of a label and a control, in the order made."""

    def __init__(self, server: "ViewServer"):
        self._server = server
        self._controls: dict[int, _Control] = {}
        self._folder: str | None = None
        self._ids = itertools.count(1)

    def _add(self, cls, spec: dict):
        control = cls(self, next(self._ids), dict(spec, folder=self._folder))
        self._controls[control.id] = control
        self._server._op("ctl", control.id, dict(control._spec))
        return control

    def add_text(self, label: str, initial_value: str = "", disabled: bool = True) -> TextHandle:
        return self._add(TextHandle, {"kind": "text", "label": label, "value": str(initial_value)})

    def add_button(self, label: str) -> ButtonHandle:
        return self._add(ButtonHandle, {"kind": "button", "label": label})

    def add_slider(self, label: str, min: float, max: float, step: float, initial_value: float) -> SliderHandle:
        if not (math.isfinite(min) and math.isfinite(max) and min < max and step > 0):
            raise ValueError(f"add_slider {label!r}: finite min < max and step > 0, got {min!r}, {max!r}, {step!r}")
        return self._add(SliderHandle, {"kind": "slider", "label": label, "min": float(min), "max": float(max),
                                        "step": float(step), "value": float(initial_value)})

    def add_dropdown(self, label: str, options, initial_value: str) -> DropdownHandle:
        options = [str(o) for o in options]
        if str(initial_value) not in options:
            raise ValueError(f"add_dropdown {label!r}: the initial value {initial_value!r} is not one of {options}")
        return self._add(DropdownHandle, {"kind": "dropdown", "label": label, "options": options,
                                          "value": str(initial_value)})

    @contextlib.contextmanager
    def add_folder(self, label: str):
        """`with panel.add_folder("Replay"):` the controls made inside are grouped under it."""
        before, self._folder = self._folder, str(label)
        try:
            yield
        finally:
            self._folder = before


class _Client:
    def __init__(self, number: int, connection):
        self.number, self.connection = number, connection
        self.meshes: list[int] = []  # mesh ids to send (binary) before the next JSON
        self.delta: dict = {}
        self.ready = asyncio.Event()
        self.drawn = asyncio.Event()  # the page acknowledged the last JSON message
        self.drawn.set()


def _merge(into: dict, delta: dict) -> None:
    for key, entries in delta.items():
        if key == "meshes":
            into.setdefault("meshes", []).extend(entries)
            continue
        target = into.setdefault(key, {})
        for node_id, value in entries.items():
            if key == "set" and node_id in target:
                target[node_id] = {**target[node_id], **value}
            else:
                target[node_id] = value


class ViewServer:
    """Serves the page and the scene on host:port (127.0.0.1 unless asked). Raises OSError when
    the port is taken, FileNotFoundError naming the package when three.js is missing."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080):
        for path, (file, _) in FILES.items():
            if not file.is_file():
                fix = ("install Debian's libjs-three (deps/apt-packages.txt: apt-get install libjs-three), "
                       "or set HWALL_THREE_DIR to its directory") if "three" in path else "a broken install"
                raise FileNotFoundError(f"hwall view: {file} is missing ({path} of the page): {fix}")
        self._host = host
        self.ack_wait_s = ACK_WAIT_S
        self._lock = threading.RLock()
        self._nodes: dict[int, dict] = {}    # id -> {"add": spec, "pose": [...], "vis": bool}
        self._meshes: dict[int, tuple] = {}  # id -> (header, vertices bytes, faces bytes)
        self._by_name: dict[str, Node] = {}
        self._ids = itertools.count(1)
        self._delta: dict = {}
        self._depth = 0
        self._clients: dict[int, _Client] = {}
        self._client_numbers = itertools.count(1)
        self.gui = Panel(self)
        self._files = {path: (file.read_bytes(), kind) for path, (file, kind) in FILES.items()}
        self._loop = asyncio.new_event_loop()
        started = threading.Event()
        failure: list[BaseException] = []
        self._thread = threading.Thread(target=self._serve, args=(host, port, started, failure), daemon=True,
                                        name="hwall-view-web")
        self._thread.start()
        started.wait()
        if failure:
            raise failure[0]

    # ---- serving -----------------------------------------------------------------------------

    def _serve(self, host, port, started, failure) -> None:
        from websockets.asyncio.server import serve

        asyncio.set_event_loop(self._loop)

        async def main():
            try:
                self._server = await serve(self._connection, host, port, process_request=self._http,
                                           compression=None, max_size=65536, ping_interval=None)
            except BaseException as e:  # the port taken, an unknown host: said by the constructor
                failure.append(e if isinstance(e, OSError) else OSError(f"cannot serve on {host}:{port}: {e}"))
                started.set()
                return
            self._port = self._server.sockets[0].getsockname()[1]
            started.set()
            await self._server.wait_closed()

        try:
            self._loop.run_until_complete(main())
        finally:
            self._loop.close()

    def _http(self, connection, request):
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        path = request.path.split("?", 1)[0]
        if path == WS_PATH:
            return None  # the websocket handshake goes on
        if path not in self._files:
            return connection.respond(404, f"hwall view: no {path} here; the viewer is at /\n")
        body, kind = self._files[path]
        return Response(200, "OK", Headers([("Content-Type", kind), ("Content-Length", str(len(body))),
                                            ("Cache-Control", "no-cache"), ("Connection", "close")]), body)

    async def _connection(self, connection) -> None:
        client = _Client(next(self._client_numbers), connection)
        with self._lock:  # the table as it is now; every later batch merges into client.delta
            client.meshes = list(self._meshes)
            client.delta = self._snapshot()
            self._clients[client.number] = client
        client.ready.set()
        writer = asyncio.ensure_future(self._write(client))
        try:
            async for message in connection:
                self._from_page(client, message)
        except Exception:  # a page closed or broke its connection: it simply leaves
            pass
        finally:
            with self._lock:
                self._clients.pop(client.number, None)
            writer.cancel()

    async def _write(self, client: _Client) -> None:
        try:
            while True:
                await client.ready.wait()
                try:
                    await asyncio.wait_for(client.drawn.wait(), self.ack_wait_s)
                except asyncio.TimeoutError:
                    pass
                with self._lock:
                    meshes, delta = client.meshes, client.delta
                    client.meshes, client.delta = [], {}
                    client.ready.clear()
                if meshes:
                    await client.connection.send(self._mesh_message(meshes))
                if delta:
                    client.drawn.clear()
                    await client.connection.send(json.dumps(delta, separators=(",", ":")))
        except asyncio.CancelledError:
            raise
        except Exception:  # the page went away mid-send
            return

    def _from_page(self, client: _Client, message) -> None:
        try:
            data = json.loads(message)
            if data.get("t") == "ack":
                client.drawn.set()
                return
            control = self.gui._controls[int(data["id"])]
        except (ValueError, KeyError, TypeError, AttributeError):
            return  # not ours: a page of another version, or garbage; ignored
        # A control's callback may take time (a replay's seek): not on the serving loop.
        self._loop.run_in_executor(None, self._call, control, client.number, data)

    @staticmethod
    def _call(control, client, data) -> None:
        try:
            control._from_page(client, data)
        except Exception as e:
            print(f"hwall view: the panel's {control._spec.get('label')!r} failed ({type(e).__name__}: {e})",
                  file=sys.stderr)

    def _snapshot(self) -> dict:
        out = {"add": {}, "pose": {}, "vis": {}, "ctl": {}}
        for node_id, node in self._nodes.items():
            out["add"][node_id] = node["add"]
            out["pose"][node_id] = node["pose"]
            out["vis"][node_id] = node["vis"]
        for control_id, control in self.gui._controls.items():
            out["ctl"][control_id] = dict(control._spec)
        return {k: v for k, v in out.items() if v}

    def _mesh_message(self, ids) -> bytes:
        headers, blobs, offset = [], [], 0
        for mesh_id in ids:
            header, v, f = self._meshes[mesh_id]
            headers.append(dict(header, v=[offset, len(v) // 12], f=[offset + len(v), len(f) // 12]))
            blobs += [v, f]
            offset += len(v) + len(f)
        text = json.dumps({"meshes": headers}, separators=(",", ":")).encode()
        pad = (-(4 + len(text))) % 4
        return struct.pack("<I", len(text)) + text + b"\0" * pad + b"".join(blobs)

    # ---- the table ---------------------------------------------------------------------------

    @contextlib.contextmanager
    def atomic(self):
        """What is set inside goes to the pages as one message, at the end of the block."""
        with self._lock:
            self._depth += 1
        try:
            yield
        finally:
            with self._lock:
                self._depth -= 1
                if self._depth == 0:
                    self._deliver()

    def _op(self, key: str, node_id: int, value, merge: bool = False) -> None:
        with self._lock:
            entries = self._delta.setdefault(key, {})
            entries[node_id] = {**entries[node_id], **value} if merge and node_id in entries else value
            node = self._nodes.get(node_id) if key in ("pose", "vis") else None
            if node is not None:
                node[key] = value
            if self._depth == 0:
                self._deliver()

    def _pose(self, node: Node) -> None:
        self._op("pose", node.id, _rounded(node.position) + _rounded(node.wxyz))

    def _deliver(self) -> None:
        delta, self._delta = self._delta, {}
        if not delta or not self._clients:
            return
        for client in self._clients.values():
            if "meshes" in delta:
                client.meshes.extend(delta["meshes"])
            _merge(client.delta, {k: v for k, v in delta.items() if k != "meshes"})
            self._loop.call_soon_threadsafe(client.ready.set)

    def _add(self, name: str, spec: dict, position, wxyz, visible: bool) -> Node:
        if not name.startswith("/") or name.endswith("/") or "//" in name:
            raise ValueError(f"a scene node's name is a path like /target/wall, got {name!r}")
        with self._lock:
            old = self._by_name.get(name)
            node_id = old.id if old is not None else next(self._ids)
            handle = Node(self, node_id, name, position, wxyz, visible)
            self._by_name[name] = handle
            add = dict(spec, n=name)
            self._nodes[node_id] = {"add": add, "pose": None, "vis": bool(visible)}
            with self.atomic():
                self._delta.setdefault("add", {})[node_id] = add
                self._pose(handle)
                self._op("vis", node_id, bool(visible))
            return handle

    def add_frame(self, name: str, position=(0.0, 0.0, 0.0), wxyz=(1.0, 0.0, 0.0, 0.0), visible: bool = True) -> Node:
        return self._add(name, {"k": "frame"}, position, wxyz, visible)

    def add_mesh(self, name: str, vertices, faces, rgb, opacity: float = 1.0, position=(0.0, 0.0, 0.0),
                 wxyz=(1.0, 0.0, 0.0, 0.0)) -> Node:
        """Triangles (vertices (V, 3) in the node's frame, faces (F, 3) indices), sent once as
        binary arrays."""
        v = np.ascontiguousarray(vertices, dtype="<f4")
        f = np.ascontiguousarray(faces, dtype="<u4")
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or (f.size and f.max() >= len(v)):
            raise ValueError(f"add_mesh {name!r}: vertices (V, 3) and faces (F, 3) indexing them, got "
                             f"{v.shape} and {f.shape}")
        with self._lock, self.atomic():
            handle = self._add(name, {"k": "mesh"}, position, wxyz, True)
            self._meshes[handle.id] = ({"id": handle.id, "name": name, "c": [int(c) for c in rgb],
                                        "o": float(opacity)}, v.tobytes(), f.tobytes())
            self._delta.setdefault("meshes", []).append(handle.id)
            return handle

    def add_box(self, name: str, dimensions, rgb, opacity: float = 1.0, position=(0.0, 0.0, 0.0),
                wxyz=(1.0, 0.0, 0.0, 0.0), visible: bool = True) -> Node:
        return self._add(name, {"k": "box", "d": _rounded(dimensions), "c": list(rgb), "o": float(opacity)},
                         position, wxyz, visible)

    def add_sphere(self, name: str, radius: float, rgb, detail: int = 1, wireframe: bool = False,
                   position=(0.0, 0.0, 0.0), visible: bool = True) -> Node:
        """An icosphere (detail: its subdivisions)."""
        return self._add(name, {"k": "sphere", "r": float(radius), "detail": int(detail), "wire": bool(wireframe),
                                "c": list(rgb), "o": 1.0}, position, (1.0, 0.0, 0.0, 0.0), visible)

    def add_cylinder(self, name: str, radius: float, height: float, rgb, position=(0.0, 0.0, 0.0),
                     visible: bool = True) -> Node:
        """Along the node's z axis, centred on its origin."""
        return self._add(name, {"k": "cylinder", "r": float(radius), "h": float(height), "c": list(rgb), "o": 1.0},
                         position, (1.0, 0.0, 0.0, 0.0), visible)

    def add_points(self, name: str, points, rgb, size_m: float, visible: bool = True) -> Node:
        """Square points of size_m (world size), at points (N, 3) in the node's frame."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        return self._add(name, {"k": "points", "p": [round(float(x), 4) for x in p.ravel()], "size": float(size_m),
                                "c": list(rgb)}, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), visible)

    def add_grid(self, name: str, size_m: float, cell_m: float) -> Node:
        """A floor grid in the node's xy plane."""
        return self._add(name, {"k": "grid", "size": float(size_m), "cells": int(round(size_m / cell_m))},
                         (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), True)

    # ---- the address ------------------------------------------------------------------------

    def get_host(self) -> str:
        return self._host

    def get_port(self) -> int:
        return self._port

    def clients(self) -> int:
        """Pages connected now."""
        with self._lock:
            return len(self._clients)

    def stop(self) -> None:
        if self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._server.close)
            self._thread.join(timeout=10)


__all__ = ["ButtonHandle", "DropdownHandle", "Node", "Panel", "SliderHandle", "TextHandle", "ViewServer"]
