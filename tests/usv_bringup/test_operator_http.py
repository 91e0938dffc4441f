"""The operator station without ROS or a browser: its state core and its HTTP/SSE interface.

A fake backend plans with the planner API (usv_planner.api) and records the commands; the
server binds to 127.0.0.1 on a free port.
"""

from __future__ import annotations

import http.client
import json
import math
import pathlib
import socket

import numpy as np
import pytest
import shapely

from usv_bringup.operator_core import BackendError, Station, plan_view_of
from usv_bringup.operator_http import OperatorServer, ServerConfig
from usv_planner.api import plan_mission_file

POND = pathlib.Path(__file__).resolve().parents[1] / "data" / "small_pond.geojson"
TOKEN = "test-token-0123456789"


class FakeBackend:
    def __init__(self) -> None:
        self.commands: list[tuple[str, object]] = []
        self.plans: list[str] = []
        self.refuse = ""

    def plan(self, mission_path: str):
        self.plans.append(mission_path)
        return plan_view_of(plan_mission_file(mission_path))

    def command(self, command: str, home_path) -> str:
        if self.refuse:
            raise BackendError(self.refuse)
        self.commands.append((command, home_path))
        return f"{command} done"


@pytest.fixture
def station(tmp_path):
    backend = FakeBackend()
    st = Station(backend, str(POND), save_dir=str(tmp_path / "missions"))
    return st


@pytest.fixture
def server(station):
    srv = OperatorServer(station, ServerConfig(port=0, token=TOKEN), log=lambda _: None)
    srv.start()
    yield srv
    srv.close()


def request(srv, method, path, body=None, token=TOKEN, raw=None, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=30)
    hdrs = dict(headers or {})
    if token:
        hdrs["Authorization"] = f"Bearer {token}"
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    if data is not None:
        hdrs.setdefault("Content-Type", "application/json")
    conn.request(method, path, body=data, headers=hdrs)
    resp = conn.getresponse()
    payload = resp.read()
    conn.close()
    ctype = resp.getheader("Content-Type", "")
    return resp.status, (json.loads(payload) if "json" in ctype else payload)


def edited_features(srv):
    _, view = request(srv, "GET", "/api/mission")
    return view["features"]


# --------------------------------------------------------------------------- the page


def test_page_and_assets_are_served_by_the_station_itself(server):
    status, page = request(server, "GET", "/", token=None)
    assert status == 200
    text = page.decode()
    assert "/static/app.js" in text and "/static/style.css" in text
    # no CDN: every src/href is local (or a data: URL)
    for attr in ("src=", "href="):
        for part in text.split(attr)[1:]:
            url = part[1:].split(part[0])[0]
            assert url.startswith(("/", "data:")), url
    for name in ("app.js", "style.css"):
        status, body = request(server, "GET", f"/static/{name}", token=None)
        assert status == 200 and len(body) > 500
        assert b"http://" not in body.replace(b'"http://www.w3.org/2000/svg"', b"")
    assert request(server, "GET", "/static/../operator_core.py", token=None)[0] == 404
    assert request(server, "GET", "/nothing", token=None)[0] == 404


def test_state_has_the_documented_fields(server):
    status, st = request(server, "GET", "/api/state", token=None)
    assert status == 200
    for key in ("pose", "lat", "lon", "progress", "swept_fraction", "cross_track_m", "mode"):
        assert key in st
    assert st["mode"] == "idle" and st["pose"] is None and isinstance(st["health"], dict)
    server.station.on_pose(3.0, -2.0, 0.5, 0.4)
    st = request(server, "GET", "/api/state", token=None)[1]
    assert st["pose"] == {"x": 3.0, "y": -2.0, "yaw": 0.5}
    assert abs(st["lat"] - 37.459) < 1e-3 and abs(st["lon"] - 126.952) < 1e-3


def test_mission_view_is_in_the_map_frame(server):
    view = request(server, "GET", "/api/mission", token=None)[1]
    roles = [f["role"] for f in view["features"]]
    assert roles.count("shoreline") == 1 and "target" in roles and "dead_zone" in roles
    shore = next(f for f in view["features"] if f["role"] == "shoreline")
    xs = [p[0] for p in shore["rings"][0]]
    assert 50 < max(xs) - min(xs) < 70  # the pond is 60 m wide, in metres


# --------------------------------------------------------------------------- auth


@pytest.mark.parametrize("token", [None, "wrong-token-xxxxxxxx"])
def test_commands_and_mission_changes_need_the_token(server, token):
    backend = server.station.backend
    for path, body in [
        ("/api/command", {"command": "stop"}),
        ("/api/mission", {"features": []}),
        ("/api/mission/load", {"geojson": {}}),
        ("/api/plan", {}),
    ]:
        status, answer = request(server, "POST", path, body, token=token)
        assert status == 401, path
        assert "token" in answer["error"]
    assert backend.commands == [] and backend.plans == []
    assert server.station.plan is None


def test_viewing_can_require_the_token(station):
    srv = OperatorServer(
        station, ServerConfig(port=0, token=TOKEN, open_viewing=False), log=lambda _: None
    )
    srv.start()
    try:
        assert request(srv, "GET", "/api/state", token=None)[0] == 401
        assert request(srv, "GET", "/", token=None)[0] == 401
        assert request(srv, "GET", "/api/state")[0] == 200
        assert request(srv, "GET", f"/?token={TOKEN}", token=None)[0] == 200
    finally:
        srv.close()


def test_a_token_is_generated_when_none_is_configured(station):
    a = OperatorServer(station, ServerConfig(port=0), log=lambda _: None)
    b = OperatorServer(station, ServerConfig(port=0), log=lambda _: None)
    try:
        assert len(a.token) >= 16 and a.token != b.token
        assert a.httpd.server_address[0] == "127.0.0.1"  # localhost by default
    finally:
        a.httpd.server_close()
        b.httpd.server_close()


# --------------------------------------------------------------------------- bad requests


def test_bad_requests_get_a_4xx_with_a_reason_and_change_nothing(server):
    st = server.station
    before = request(server, "GET", "/api/mission")[1]
    cases = [
        ("/api/command", {"command": "self_destruct"}, None, 400, "unknown command"),
        ("/api/command", {}, None, 400, "unknown command"),
        ("/api/command", None, b"{not json", 400, "malformed JSON"),
        ("/api/command", None, b'{"command": NaN}', 400, "malformed JSON"),
        ("/api/command", None, b"[1, 2]", 400, "JSON object"),
        ("/api/command", None, b"\xff\xfe", 400, "malformed JSON"),
        (
            "/api/mission",
            None,
            b'{"features": [{"role": "target", "rings": [[[0, NaN]]]}]}',
            400,
            "NaN",
        ),
        ("/api/mission", {"features": "all"}, None, 400, "features"),
        (
            "/api/mission",
            {"features": [{"role": "target", "rings": [[["a", 1]]]}]},
            None,
            400,
            "ring",
        ),
        ("/api/mission/load", {"geojson": [1]}, None, 400, "GeoJSON"),
    ]
    for path, body, raw, code, reason in cases:
        status, answer = request(server, "POST", path, body, raw=raw)
        assert status == code, (path, body, raw, answer)
        assert reason in answer["error"], answer
    assert st.backend.commands == []
    assert request(server, "GET", "/api/mission")[1] == before
    assert request(server, "PUT", "/api/command", {"command": "stop"})[0] == 405


def test_a_50_mb_body_is_refused_unread(server):
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=30)
    head = (
        "POST /api/mission HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        f"Authorization: Bearer {TOKEN}\r\nContent-Length: {50 * 1024 * 1024}\r\n\r\n"
    )
    sock.sendall(head.encode() + b'{"features": [' + b" " * 65536)
    answer = b""
    while b"\r\n\r\n" not in answer or not answer.rstrip().endswith(b"}"):
        chunk = sock.recv(65536)
        if not chunk:
            break
        answer += chunk
    sock.close()
    assert answer.startswith(b"HTTP/1.0 413") or answer.startswith(b"HTTP/1.1 413")
    assert b"max" in answer
    assert server.station.saved and server.station.mission.name == "small_pond"


def test_missing_content_length_is_refused(server):
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=30)
    sock.sendall(f"POST /api/command HTTP/1.0\r\nAuthorization: Bearer {TOKEN}\r\n\r\n".encode())
    answer = sock.recv(65536)
    sock.close()
    assert b" 411 " in answer.split(b"\r\n")[0]


def test_a_mission_with_nan_is_refused(server):
    text = POND.read_text().replace("126.95166092", "NaN", 1)
    status, answer = request(
        server, "POST", "/api/mission/load", raw=('{"geojson": ' + text + "}").encode()
    )
    assert status == 400 and "NaN" in answer["error"]
    doc = json.loads(POND.read_text())
    doc["usv"]["lane_spacing_m"] = 1e999  # inf in JSON number form: refused by the mission rules
    status, answer = request(server, "POST", "/api/mission/load", raw=json.dumps(doc).encode())
    assert status in (400, 422), answer
    assert server.station.mission.name == "small_pond"


# --------------------------------------------------------------------------- editing


def test_edit_save_and_fault_named_next_to_its_feature(server, tmp_path):
    features = edited_features(server)
    n = len(features)
    # A new target that leaves the water: the mission rule's error line, with its feature index.
    features.append(
        {"role": "target", "name": "outside", "rings": [[[0, 0], [500, 0], [500, 10], [0, 10]]]}
    )
    status, answer = request(server, "POST", "/api/mission", {"features": features})
    assert status == 422
    assert answer["feature"] == n
    assert answer["error"] == (
        f"small_pond.geojson: feature {n} (target 'outside'): target is not inside the water"
        + answer["error"].split("target is not inside the water")[1]
    )
    assert not (tmp_path / "missions" / "small_pond.geojson").exists()
    # A valid edit: move a vertex of the target, delete the dead zone, draw a new target.
    features = edited_features(server)
    target = next(f for f in features if f["role"] == "target")
    target["rings"][0][0] = [target["rings"][0][0][0] - 1.0, target["rings"][0][0][1]]
    target["rings"][0][-1] = list(target["rings"][0][0])
    features = [f for f in features if f["role"] != "dead_zone"]
    features.append(
        {"role": "dead_zone", "name": "buoy", "rings": [[[20, 8], [22, 8], [22, 10], [20, 10]]]}
    )
    status, view = request(server, "POST", "/api/mission", {"features": features})
    assert status == 200, view
    saved = tmp_path / "missions" / "small_pond.geojson"
    assert view["saved"] and view["path"] == str(saved)
    from usv_planner.mission import load_mission

    mission = load_mission(saved)
    assert mission.dead_zone_names == ("buoy",)
    assert mission.target_names == ("strip",)
    # the moved vertex: the other features kept to the millimetre
    moved = np.asarray(mission.targets[0].exterior.coords)
    assert np.min(np.hypot(*(moved - target["rings"][0][0]).T)) < 1e-3


def test_loading_an_uploaded_mission(server):
    doc = json.loads(POND.read_text())
    doc["usv"]["name"] = "other_pond"
    status, view = request(server, "POST", "/api/mission/load", {"geojson": doc, "name": "o.json"})
    assert status == 200 and view["name"] == "other_pond" and not view["saved"]
    assert request(server, "POST", "/api/plan", {})[0] == 409  # save first
    bad = json.loads(POND.read_text())
    bad["features"] = [f for f in bad["features"] if f["properties"]["role"] != "target"]
    status, answer = request(server, "POST", "/api/mission/load", {"geojson": bad})
    assert status == 422 and "has no target feature" in answer["error"]
    assert server.station.mission.name == "other_pond"


# --------------------------------------------------------------------------- plan, commands


def test_plan_then_commands_reach_the_backend(server):
    st = server.station
    status, answer = request(server, "POST", "/api/command", {"command": "start"})
    assert status == 409 and "plan" in answer["error"]
    status, plan = request(server, "POST", "/api/plan", {})
    assert status == 200
    assert plan["cells"] and plan["segments"] and len(plan["path"]) > 2
    for key in ("length_m", "turns", "swept_fraction", "cells", "transit_length_m"):
        assert key in plan["stats"]
    assert plan["stats"]["cells"] == len(plan["cells"])
    assert {s["kind"] for s in plan["segments"]} >= {"lane", "transit"}
    assert request(server, "GET", "/api/state")[1]["mode"] == "planned"
    for command in ("start", "pause", "resume", "stop"):
        status, answer = request(server, "POST", "/api/command", {"command": command})
        assert status == 200 and answer["message"] == f"{command} done"
    st.on_pose(6.0, 3.0, 0.0, 0.0)  # inside the dead zone 'net': out first, then home
    status, _ = request(server, "POST", "/api/command", {"command": "return_home"})
    assert status == 200
    names = [c for c, _ in st.backend.commands]
    assert names == ["start", "pause", "resume", "stop", "return_home"]
    home_path = st.backend.commands[-1][1]
    assert home_path is not None and np.allclose(home_path[-1], st.mission.home)
    assert np.allclose(home_path[0], [6.0, 3.0])
    legs = shapely.LineString(home_path[1:])
    assert legs.intersection(st.mission.dead_zones[0]).length < 0.05
    st.backend.refuse = "cannot pause: stopped"
    status, answer = request(server, "POST", "/api/command", {"command": "pause"})
    assert status == 409 and "cannot pause" in answer["error"]


def test_modes_follow_the_follower_status(station):
    assert station.mode() == "idle"
    station.request_plan()
    assert station.mode() == "planned"
    for state, mode in [
        (1, "running"),
        (5, "paused"),
        (6, "returning"),
        (3, "stopped"),
        (2, "done"),
        (0, "planned"),
    ]:
        station.on_follower_status(state, 0.5, 0.1, 100.0, "m")
        assert station.mode() == mode


def test_swept_area_grows_along_the_track(station):
    t = [0.0]
    station.clock = lambda: t[0]
    station.request_plan()
    station.command("start")
    station.on_follower_status(1, 0.0, 0.0, 100.0, "following the path")
    mission = station.mission
    x0, y0, x1, y1 = mission.cleanable.bounds
    for x in np.linspace(x0 - 2, x1 + 2, 200):
        t[0] += 0.1
        station.on_pose(float(x), (y0 + y1) / 2, 0.0, 0.5)
    t[0] += 2.0
    frac = station.swept_fraction()
    width = y1 - y0
    # one pass of the 2 m width across a strip of this height
    assert 0.5 * min(1.0, 2.0 / width) < frac <= 1.0
    version, polygons = station.swept_geometry()
    assert polygons and version > 0
    assert station.state()["swept_fraction"] == pytest.approx(frac, abs=1e-3)


def test_health_events_and_battery(station):
    t = [0.0]
    station.clock = lambda: t[0]
    station.on_diagnostic("teensy_bridge: link", 0, "link up")
    station.on_diagnostic("teensy_bridge: link", 2, "link lost")
    station.on_battery(15.2, 0.8)
    st = station.state()
    assert st["health"]["teensy_bridge: link"] == {"level": "ERROR", "message": "link lost"}
    assert st["battery"]["voltage"] == 15.2
    assert any("link lost" in e["text"] for e in station.events_since(0))
    t[0] += 10.0
    assert station.state()["health"]["teensy_bridge: link"]["level"] == "STALE"
    station.on_pose(math.nan, 0.0, 0.0, 0.0)  # a bad pose is dropped
    assert station.state()["pose"] is None


def test_stream_sends_updates(server):
    server.station.on_pose(1.0, 2.0, 0.0, 0.0)
    server.station.event("INFO", "hello")
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    conn.request("GET", "/api/stream")
    resp = conn.getresponse()
    assert resp.status == 200 and resp.getheader("Content-Type") == "text/event-stream"
    updates = []
    while len(updates) < 3:
        line = resp.fp.readline().decode()
        if line.startswith("data: "):
            updates.append(json.loads(line[6:]))
    conn.close()
    assert updates[0]["state"]["pose"] == {"x": 1.0, "y": 2.0, "yaw": 0.0}
    assert updates[0]["track"] == [[1.0, 2.0]] and updates[1]["track"] == []
    assert any(e["text"] == "hello" for e in updates[0]["events"])
    assert "swept" in updates[0] and "swept" not in updates[1]


def test_server_survives_many_clients_and_closes(station):
    srv = OperatorServer(
        station, ServerConfig(port=0, token=TOKEN, max_connections=4), log=lambda _: None
    )
    srv.start()
    streams = []
    try:
        for _ in range(4):
            c = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=30)
            c.request("GET", "/api/stream")
            streams.append((c, c.getresponse()))
        assert request(srv, "GET", "/api/state")[0] == 503
    finally:
        srv.close()
    for c, _ in streams:
        c.close()
