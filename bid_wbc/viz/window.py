"""A server-less meshcat window that records what it is sent.

``meshcat.Visualizer(window=RecordingWindow())`` behaves like a live visualizer but keeps every
command (as the plain dict ``command.lower()`` that meshcat would msgpack and send) and the
resulting scene state, the way meshcat's ZMQ server keeps it.  It serves two jobs:

* tests inspect the scene without a browser (``transform(path)``, ``property(path, name)``);
* :mod:`bid_wbc.viz.recording` turns the recorded scene into a static HTML page
  (:mod:`bid_wbc.viz.page`; ``vis.static_html()`` works and needs no server).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .page import render_html


@dataclass
class SceneNode:
    """State of one meshcat path: the lowered set_object / set_transform / set_property dicts."""

    object: dict | None = None
    transform: dict | None = None
    properties: dict = field(default_factory=dict)   # property name -> lowered command


class RecordingWindow:
    """Drop-in for ``meshcat.visualizer.ViewerWindow`` that needs no server."""

    web_url = None
    zmq_url = None

    def __init__(self, keep_commands: bool = True):
        self.keep_commands = keep_commands
        self.commands: list[dict] = []
        self.nodes: dict[str, SceneNode] = {}
        self.animation: dict | None = None
        self.waits = 0   # calls of wait() (a live server blocks there until a browser connects)

    # -- the ViewerWindow interface used by meshcat.Visualizer ------------------------------
    def send(self, command) -> None:
        data = command.lower()
        if self.keep_commands:
            self.commands.append(data)
        kind, path = data["type"], data.get("path", "")
        if kind == "set_animation":
            self.animation = data
        elif kind == "delete":
            self._delete(path)
        elif kind == "set_object":
            self._node(path).object = data
            self._node(path).properties = {}
        elif kind == "set_transform":
            self._node(path).transform = data
        elif kind == "set_property":
            self._node(path).properties[data["property"]] = data

    def get_scene(self) -> str:
        """Static HTML of the current scene (what ``Visualizer.static_html()`` returns)."""
        return render_html(self.scene_commands())

    def open(self):
        return self

    def wait(self):
        self.waits += 1
        return "ok"

    # -- inspection --------------------------------------------------------------------------
    def scene_commands(self) -> list[dict]:
        """Commands that rebuild the current scene: per path object, properties, transform;
        then the animation."""
        out: list[dict] = []
        for node in self.nodes.values():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties.values())
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def transform(self, path: str) -> np.ndarray:
        """Last 4x4 transform sent to ``path`` (identity if none)."""
        node = self.nodes.get(path)
        if node is None or node.transform is None:
            return np.eye(4)
        return np.array(node.transform["matrix"], dtype=float).reshape(4, 4).T

    def property(self, path: str, name: str, default=None):
        """Last value of property ``name`` sent to ``path``."""
        node = self.nodes.get(path)
        if node is None or name not in node.properties:
            return default
        return node.properties[name]["value"]

    def objects(self) -> dict[str, dict]:
        """path -> lowered set_object command, for every path holding an object."""
        return {path: node.object for path, node in self.nodes.items() if node.object is not None}

    def clear_commands(self) -> None:
        self.commands.clear()

    # -- internals ---------------------------------------------------------------------------
    def _node(self, path: str) -> SceneNode:
        node = self.nodes.get(path)
        if node is None:
            node = self.nodes[path] = SceneNode()
        return node

    def _delete(self, path: str) -> None:
        path = path.rstrip("/")
        if path == "":
            self.nodes.clear()
            self.animation = None
            return
        for key in [k for k in self.nodes if k == path or k.startswith(path + "/")]:
            del self.nodes[key]
