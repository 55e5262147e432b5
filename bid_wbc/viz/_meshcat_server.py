"""Meshcat's ZMQ/websocket bridge bound to the loopback address only (run as a subprocess).

meshcat 0.3.2 binds its ZMQ socket to ``host`` (127.0.0.1) but starts its web server with
tornado's ``Application.listen(port)`` and no address, i.e. on 0.0.0.0 and [::].  This launcher
passes ``address="127.0.0.1"`` to that call (and survives browsers that close mid-run), prints ``zmq_url=...`` and ``web_url=...`` on two
lines, then runs the bridge until its parent process goes away.

Usage: ``python -m bid_wbc.viz._meshcat_server [--port PORT] [--parent-pid PID]``
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time

LOOPBACK = "127.0.0.1"


def _loopback_bridge_class():
    import tornado.web
    import tornado.websocket
    from meshcat.servers import zmqserver

    class LoopbackApplication(tornado.web.Application):
        def listen(self, port, address=None, **kwargs):   # noqa: D401 - tornado signature
            return super().listen(port, address=LOOPBACK, **kwargs)

    class StreamReplies:
        """Stands in for the bridge's REP socket: replies go through the ZMQStream.

        meshcat 0.3.2 answers each request with a raw ``socket.send`` while a ZMQStream polls the
        same socket; with pyzmq 27 / tornado 6 that send can swallow the edge-triggered read
        event of the next request, which is then never answered (the simulation blocks in
        ``Visualizer.send`` as soon as a browser is connected).  Sending through the stream
        keeps its event handling consistent."""

        def __init__(self, stream):
            self._stream = stream

        def send(self, data, *args, **kwargs):
            self._stream.send(data, *args, **kwargs)

        def __getattr__(self, name):
            return getattr(self._stream.socket, name)

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def setup_zmq(self, url):
            _, stream, bound_url = super().setup_zmq(url)
            return StreamReplies(stream), stream, bound_url

        def forward_to_websockets(self, frames):
            # meshcat 0.3.2 writes to every socket in the pool; a browser tab that has just
            # closed raises WebSocketClosedError there, the ZMQ request is never answered and
            # the simulation blocks forever.  Drop closed sockets instead.
            _, _, data = frames
            for websocket in list(self.websocket_pool):
                try:
                    websocket.write_message(data, binary=True)
                except tornado.websocket.WebSocketClosedError:
                    self.websocket_pool.discard(websocket)

        def make_app(self):
            return LoopbackApplication([
                (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache,
                 {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}),
                (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
            ])

    return LoopbackBridge


def _exit_with_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(0)
        time.sleep(0.5)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=None, help="web port (default: first free from 7000)")
    parser.add_argument("--zmq-port", type=int, default=None, help="ZMQ port (default: first free from 6000)")
    parser.add_argument("--parent-pid", type=int, default=None, help="exit when this process is gone")
    args = parser.parse_args(argv)

    bridge_class = _loopback_bridge_class()
    zmq_url = None if args.zmq_port is None else f"tcp://{LOOPBACK}:{args.zmq_port}"
    bridge = bridge_class(zmq_url=zmq_url, host=LOOPBACK, port=args.port)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    # Nothing reads our stdout from now on: never block on a full pipe.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    if args.parent_pid is not None:
        threading.Thread(target=_exit_with_parent, args=(args.parent_pid,), daemon=True).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
