"""The operator station's HTTP server (standard library only): the page, a JSON API and a live
stream of Server-Sent Events. No ROS here: it serves a usv_bringup.operator_core.Station.

    GET  /                   the page (every asset from this server: no CDN, no tiles needed)
    GET  /static/<file>      the page's script and style sheet
    GET  /api/state          one JSON object: mode, pose {x, y, yaw} (map), lat, lon, progress,
                             swept_fraction, cross_track_m, speed, health, battery, ...
    GET  /api/mission        the mission in the map frame (features, home, datum)
    GET  /api/plan           the plan: cells, path, segments and the plan.json figures
    GET  /api/swept          the area swept so far (polygons, map)
    GET  /api/config         the page's settings (tile URL, stream rate)
    GET  /api/stream         text/event-stream at stream_hz: state, new track points, events,
                             the swept area when it changed
    POST /api/command        {"command": "start"|"pause"|"resume"|"return_home"|"stop"}
    POST /api/mission/load   {"geojson": {...}} a mission file's contents (validated)
    POST /api/mission        {"features": [...]} the edited features: validated, then saved
    POST /api/plan           {} plan the saved mission

Every POST needs ``Authorization: Bearer <token>`` (else 401 and nothing happens); the GETs too
when viewing is not open (the page and the stream also take ``?token=``). Bad requests get a 4xx
with {"error": reason} and change nothing.
"""

from __future__ import annotations

import hmac
import http.server
import json
import math
import pathlib
import secrets
import threading
import urllib.parse
from dataclasses import dataclass

from usv_bringup.operator_core import RequestError, Station

#: Environment variable with the token when none is configured (keeps it off command lines).
TOKEN_ENV = "USV_OPERATOR_TOKEN"
WEB_DIR = pathlib.Path(__file__).resolve().parent / "operator_web"
STATIC_FILES = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "style.css": "text/css; charset=utf-8",
}


def _reject_constant(name: str):
    raise ValueError(f"{name} is not valid JSON")


@dataclass(frozen=True)
class ServerConfig:
    """host: bind address (localhost by default; the boat's address on the boat). port: 0 picks
    a free one. token: empty generates one. open_viewing: GETs without the token.
    max_body_bytes: larger POST bodies get 413. stream_hz: SSE rate. tile_url: optional
    background tiles ({z}/{x}/{y} template), drawn only when set."""

    host: str = "127.0.0.1"
    port: int = 8080
    token: str = ""
    open_viewing: bool = True
    max_body_bytes: int = 5_000_000
    stream_hz: float = 5.0
    max_connections: int = 32
    tile_url: str = ""

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port must be in [0, 65535], got {self.port}")
        if not (math.isfinite(self.stream_hz) and 1.0 <= self.stream_hz <= 50.0):
            raise ValueError(f"stream_hz must be in [1, 50], got {self.stream_hz}")
        if self.max_body_bytes < 1024:
            raise ValueError(f"max_body_bytes must be >= 1024, got {self.max_body_bytes}")
        if self.token and len(self.token) < 8:
            raise ValueError("token must be at least 8 characters")
        if self.tile_url and not self.tile_url.startswith(("http://", "https://")):
            raise ValueError(f"tile_url must be an http(s) URL template, got {self.tile_url!r}")


class _Handler(http.server.BaseHTTPRequestHandler):
    server_version = "usv-operator/1"
    timeout = 15.0  # s: a client that stops talking is dropped
    station: Station
    server_ref: OperatorServer

    # ------------------------------------------------------------------ plumbing
    def log_message(self, format: str, *args) -> None:  # noqa: A002 (the base class' name)
        self.server_ref.log(f"{self.address_string()} {format % args}")

    def _send(self, status: int, body: bytes, content_type: str, extra: dict | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", self.server_ref.csp)
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj: object, extra: dict | None = None) -> None:
        body = json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()
        self._send(status, body, "application/json", extra)

    def _error(self, status: int, reason: str, **more) -> None:
        self._json(status, {"error": reason, **more})

    def _authorized(self, query: dict) -> bool:
        token = self.server_ref.token
        header = self.headers.get("Authorization", "")
        given = header[7:].strip() if header.startswith("Bearer ") else ""
        given = given or query.get("token", [""])[0]
        return bool(given) and hmac.compare_digest(given.encode(), token.encode())

    def _unauthorized(self) -> None:
        self.close_connection = True
        self._json(401, {"error": "a valid token is needed"}, {"WWW-Authenticate": "Bearer"})

    def _body(self) -> dict:
        length = self.headers.get("Content-Length")
        if length is None:
            raise RequestError(411, "Content-Length is required")
        try:
            n = int(length)
        except ValueError:
            raise RequestError(400, "Content-Length is not a number") from None
        if n < 0:
            raise RequestError(400, "Content-Length is negative")
        if n > self.server_ref.config.max_body_bytes:
            self.close_connection = True  # the body is not read
            raise RequestError(
                413, f"body of {n} bytes (max {self.server_ref.config.max_body_bytes})"
            )
        raw = self.rfile.read(n)
        if len(raw) != n:
            raise RequestError(400, "body shorter than Content-Length")
        try:
            obj = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
        except (ValueError, RecursionError) as exc:
            raise RequestError(400, f"malformed JSON: {str(exc).splitlines()[0][:200]}") from None
        if not isinstance(obj, dict):
            raise RequestError(400, "the body must be a JSON object")
        return obj

    # ------------------------------------------------------------------ dispatch
    def do_GET(self) -> None:  # noqa: N802 (http.server's name)
        self._dispatch(self._get)

    def do_HEAD(self) -> None:  # noqa: N802
        self._dispatch(self._get)

    def do_POST(self) -> None:  # noqa: N802
        self._dispatch(self._post)

    def do_PUT(self) -> None:  # noqa: N802
        self._error(405, "method not allowed")

    do_DELETE = do_PATCH = do_PUT

    def _dispatch(self, handler) -> None:
        if not self.server_ref.enter():
            self.close_connection = True
            self._error(503, "too many connections")
            return
        try:
            url = urllib.parse.urlsplit(self.path)
            query = urllib.parse.parse_qs(url.query)
            handler(url.path, query)
        except RequestError as exc:
            extra = {} if exc.feature is None else {"feature": exc.feature}
            self._error(exc.status, exc.reason, **extra)
        except (TimeoutError, BrokenPipeError, ConnectionResetError):
            self.close_connection = True
        except Exception as exc:  # one bad request must not take the station down
            self.server_ref.log(f"error serving {self.path}: {type(exc).__name__}: {exc}")
            try:
                self._error(500, f"internal error: {type(exc).__name__}")
            except OSError:
                pass
        finally:
            self.server_ref.leave()

    def _get(self, path: str, query: dict) -> None:
        viewing = self.server_ref.config.open_viewing or self._authorized(query)
        st = self.station
        if path in ("/", "/index.html") or path.startswith("/static/"):
            name = "index.html" if not path.startswith("/static/") else path[len("/static/") :]
            if name not in STATIC_FILES:
                raise RequestError(404, f"no such file: {name}")
            if name == "index.html" and not viewing:
                self._unauthorized()
                return
            self._send(200, (WEB_DIR / name).read_bytes(), STATIC_FILES[name])
            return
        if not path.startswith("/api/"):
            raise RequestError(404, f"no such page: {path}")
        if not viewing:
            self._unauthorized()
            return
        if path == "/api/state":
            self._json(200, st.state())
        elif path == "/api/mission":
            view = st.mission_view()
            if view is None:
                raise RequestError(404, "no mission loaded")
            self._json(200, view)
        elif path == "/api/plan":
            if st.plan is None:
                raise RequestError(404, "no plan yet")
            self._json(200, st.plan.as_dict())
        elif path == "/api/swept":
            version, polygons = st.swept_geometry()
            self._json(200, {"version": version, "polygons": polygons})
        elif path == "/api/config":
            cfg = self.server_ref.config
            self._json(200, {"tile_url": cfg.tile_url, "stream_hz": cfg.stream_hz})
        elif path == "/api/stream":
            self._stream()
        else:
            raise RequestError(404, f"no such resource: {path}")

    def _post(self, path: str, query: dict) -> None:
        if path not in ("/api/command", "/api/mission", "/api/mission/load", "/api/plan"):
            raise RequestError(404, f"no such resource: {path}")
        if not self._authorized({}):  # POSTs take the token from the header only
            self._unauthorized()
            return
        body = self._body()
        st = self.station
        if path == "/api/command":
            answer = st.command(body.get("command"))
            self._json(200, {"ok": True, "message": answer, "state": st.state()})
        elif path == "/api/mission/load":
            doc = body.get("geojson")
            if not isinstance(doc, dict):
                raise RequestError(400, "'geojson' must be a GeoJSON object")
            label = body.get("name") if isinstance(body.get("name"), str) else "uploaded.geojson"
            self._json(200, st.load_text(json.dumps(doc), label[:200]))
        elif path == "/api/mission":
            self._json(200, st.save_features(body.get("features")))
        else:
            self._json(200, st.request_plan())

    # ------------------------------------------------------------------ live stream
    def _stream(self) -> None:
        """Server-Sent Events until the client leaves or the server closes."""
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Accel-Buffering", "no")
        self.end_headers()
        self.close_connection = True
        st = self.station
        period = 1.0 / self.server_ref.config.stream_hz
        track_index, event_seq, swept_version = 0, 0, -1
        self.wfile.write(b"retry: 1000\n\n")
        while not self.server_ref.closing.is_set():
            msg: dict = {"state": st.state()}
            track = st.track_since(track_index)
            msg["track_start"], msg["track"] = track_index, track
            track_index += len(track)
            events = st.events_since(event_seq)
            if events:
                event_seq = events[-1]["seq"]
            msg["events"] = events
            version, polygons = st.swept_geometry()
            if version != swept_version:
                swept_version = version
                msg["swept"] = polygons
            data = json.dumps(msg, allow_nan=False, separators=(",", ":"))
            self.wfile.write(f"event: update\ndata: {data}\n\n".encode())
            self.wfile.flush()
            self.server_ref.closing.wait(period)


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True


class OperatorServer:
    """The HTTP server around a Station; ``start()`` serves on a thread, ``close()`` stops."""

    def __init__(self, station: Station, config: ServerConfig, log=print) -> None:
        self.station = station
        self.config = config
        self.token = config.token or secrets.token_urlsafe(18)
        self.log = log
        self.closing = threading.Event()
        self._slots = threading.BoundedSemaphore(config.max_connections)
        tiles = ""
        if config.tile_url:
            parts = urllib.parse.urlsplit(config.tile_url)
            tiles = f" {parts.scheme}://{parts.netloc}"
        self.csp = (
            "default-src 'self'; img-src 'self' data:" + tiles + "; style-src 'self'; "
            "script-src 'self'; connect-src 'self'; frame-ancestors 'none'"
        )
        handler = type("Handler", (_Handler,), {"station": station, "server_ref": self})
        self.httpd = _Server((config.host, config.port), handler)
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        return self.httpd.server_address[1]

    @property
    def url(self) -> str:
        host = self.config.host
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}/"

    def enter(self) -> bool:
        return self._slots.acquire(blocking=False)

    def leave(self) -> None:
        self._slots.release()

    def start(self) -> None:
        self._thread = threading.Thread(
            target=self.httpd.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True
        )
        self._thread.start()

    def close(self) -> None:
        self.closing.set()
        self.httpd.shutdown()
        self.httpd.server_close()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
