"""Entry point of the viewer's server process: meshcat's bridge, on 127.0.0.1 only.

meshcat's own ``meshcat-server`` binds its web port on every interface; this one
binds both the web (HTTP + websocket) and the ZeroMQ port to the loopback address.
It prints ``zmq_url=...`` and ``web_url=...`` lines, then serves until killed.

Run as ``python -m clik_pin.viewer._serve [--port P] [--zmq-port Z]``.
"""

from __future__ import annotations

import argparse
import sys

HOST = "127.0.0.1"


def main(argv: list[str] | None = None) -> int:
    """Serve until killed; returns only on a startup error (exit code 1)."""
    parser = argparse.ArgumentParser(prog="python -m clik_pin.viewer._serve")
    parser.add_argument("--port", type=int, default=None, help="web port (default: free)")
    parser.add_argument("--zmq-port", type=int, default=None, help="zmq port (default: free)")
    args = parser.parse_args(argv)

    import tornado.web
    from meshcat.servers import zmqserver as zs

    class LoopbackBridge(zs.ZMQWebSocketBridge):
        def make_app(self):
            app = tornado.web.Application([
                (r"/static/(.*)", zs.StaticFileHandlerNoCache,
                 {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}),
                (r"/", zs.WebSocketHandler, {"bridge": self}),
            ])
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=HOST, **kw)
            return app

    zmq_url = None if args.zmq_port is None else f"tcp://{HOST}:{args.zmq_port}"
    try:
        bridge = LoopbackBridge(zmq_url=zmq_url, host=HOST, port=args.port)
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        return 1
    except Exception as exc:  # zmq.ZMQError is not an OSError
        print(f"error: {exc}", file=sys.stderr, flush=True)
        return 1
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
