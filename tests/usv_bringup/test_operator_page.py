"""The operator station's page in a real browser (Debian's headless Chromium through selenium)
against a simulated mission: the real stack, started by the main command's runner
(``scripts/mission.sh --operator PORT``) on the small pond.

The test draws a target on the lake, deletes the file's own target, saves and plans the
mission, starts the boat, pauses it (in a 5 m/s wind; it measures the station keeping on the
station's pose, the EKF's estimate), resumes it, checks the state over HTTP, saves a
screenshot, and finds no console errors. scripts/setup_browser.sh (run by scripts/test.sh)
installs the browser.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import time
import urllib.request

import pytest

from support.nodes import ROOT

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SMALL_POND = ROOT / "tests" / "data" / "small_pond.geojson"
TOKEN = "browser-test-token-42"
#: The new target drawn on the page (map frame, m): open water west of the dead zone and north
#: of home, clear of the file's target (which the test deletes anyway).
NEW_TARGET = [(-22.0, 5.0), (-14.0, 5.0), (-14.0, 13.0), (-22.0, 13.0)]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get_state(port: int) -> dict:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state", timeout=10) as r:
        return json.loads(r.read())


def wait_for(predicate, timeout: float, what: str, period: float = 0.25):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        try:
            last = predicate()
        except (OSError, ValueError):
            last = None
        if last:
            return last
        time.sleep(period)
    raise AssertionError(f"timed out waiting for {what} (last: {last!r})")


@pytest.fixture
def browser():
    chromium, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver_path):
        # Part of the suite, not optional: scripts/test.sh installs them (setup_browser.sh).
        pytest.fail(
            "chromium and chromium-driver are not installed and scripts/setup_browser.sh "
            "could not install them (needs root or passwordless sudo, and apt-get)"
        )
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--window-size=1400,900",
        "--no-proxy-server",
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


@pytest.fixture
def mission(tmp_path):
    port = free_port()
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            str(ROOT / "scripts" / "mission.sh"),
            "--mission",
            str(SMALL_POND),
            "--out",
            str(out),
            "--rtf",
            "10",
            "--operator",
            str(port),
            "--timeout",
            "900",
            "--quiet",
            "--wind",
            "5",
            "270",
        ],
        env={**os.environ, "USV_OPERATOR_TOKEN": TOKEN},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        wait_for(
            lambda: proc.poll() is None and get_state(port)["pose"] and get_state(port)["health"],
            240.0,
            "the stack and the station",
        )
        yield port, out, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            output, _ = proc.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            output, _ = proc.communicate()
        (tmp_path / "runner.log").write_text(output or "")


def map_click(driver, svg, point):
    """Click the page's map at map-frame ``point`` (m)."""
    from selenium.webdriver.common.action_chains import ActionChains

    dx, dy = driver.execute_script(
        """const svg = arguments[0], p = svg.createSVGPoint();
        p.x = arguments[1]; p.y = -arguments[2];
        const s = p.matrixTransform(svg.getScreenCTM()), r = svg.getBoundingClientRect();
        return [s.x - (r.left + r.width / 2), s.y - (r.top + r.height / 2)];""",
        svg,
        point[0],
        point[1],
    )
    ActionChains(driver).move_to_element_with_offset(svg, int(dx), int(dy)).click().perform()


def drift_while(port, seconds):
    """Largest distance (m) of the station's pose from its first value over ``seconds`` wall."""
    first = get_state(port)["pose"]
    worst = 0.0
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        p = get_state(port)["pose"]
        worst = max(worst, math.hypot(p["x"] - first["x"], p["y"] - first["y"]))
        time.sleep(0.2)
    return worst


def test_operator_page_draws_plans_starts_pauses_resumes(browser, mission, tmp_path):
    try:
        operate(browser, mission, tmp_path)
    except Exception as exc:
        browser.save_screenshot(str(tmp_path / "failure.png"))
        page = browser.execute_script(
            "return [document.getElementById('fault').textContent,"
            " document.getElementById('events').innerText];"
        )
        raise AssertionError(f"{exc!r}; page fault: {page[0]!r}; events:\n{page[1]}") from exc


def operate(browser, mission, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec
    from selenium.webdriver.support.ui import WebDriverWait

    port, out, proc = mission
    driver = browser
    wait = WebDriverWait(driver, 120)
    driver.get(f"http://127.0.0.1:{port}/?token={TOKEN}")
    wait.until(lambda d: d.find_element(By.ID, "link").text == "live")
    wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#layer-lake path.water"))
    assert "token" not in driver.current_url  # kept out of the address bar
    svg = driver.find_element(By.ID, "map")

    # Edit: delete the file's target, draw a new one over open water, save, plan.
    driver.find_element(By.CSS_SELECTOR, "#layer-features path.target").click()
    driver.find_element(By.ID, "delete").click()
    assert not driver.find_elements(By.CSS_SELECTOR, "#layer-features path.target")
    driver.find_element(By.ID, "draw-target").click()
    for p in NEW_TARGET:
        map_click(driver, svg, p)
    map_click(driver, svg, NEW_TARGET[0])  # the first vertex again closes the polygon
    assert len(driver.find_elements(By.CSS_SELECTOR, "#layer-features path.target")) == 1
    # vertex drag: the selected target's first handle, 1 m west
    handle = driver.find_element(By.CSS_SELECTOR, "#layer-edit circle.handle")
    from selenium.webdriver.common.action_chains import ActionChains

    px_per_m = driver.execute_script("const s = arguments[0]; return s.getScreenCTM().a;", svg)
    ActionChains(driver).click_and_hold(handle).move_by_offset(
        -int(px_per_m), 0
    ).release().perform()
    # The startup plan (the file's targets) is on the page already; ours replaces it.
    wait.until(lambda d: "lane_length_m" in d.find_element(By.ID, "plan-figures").text)
    startup_plan = driver.find_element(By.ID, "plan-figures").text
    driver.find_element(By.ID, "plan").click()
    wait.until(lambda d: d.find_element(By.ID, "plan-figures").text not in ("", startup_plan))
    wait.until(lambda d: "cells1" in d.find_element(By.ID, "plan-figures").text.replace(" ", ""))
    wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#layer-plan path.lane"))
    wait.until(ec.text_to_be_present_in_element((By.ID, "plan-figures"), "turns"))
    saved = json.loads((out / "missions" / "small_pond.geojson").read_text())
    targets = [f for f in saved["features"] if f["properties"]["role"] == "target"]
    assert len(targets) == 1 and targets[0]["properties"]["name"] == "target 1"
    from usv_planner.mission import load_mission

    drawn = load_mission(out / "missions" / "small_pond.geojson").targets[0]
    assert drawn.bounds[0] == pytest.approx(-23.0, abs=0.3)  # the dragged vertex
    assert drawn.area == pytest.approx(64.0 + 4.0, abs=3.0)
    assert get_state(port)["mode"] == "planned"

    # Start, watch it run, pause (station keeping), resume.
    driver.find_element(By.ID, "cmd-start").click()
    wait_for(lambda: get_state(port)["progress"] > 0.15, 300.0, "progress under way")
    assert driver.find_element(By.ID, "mode").text == "running"
    wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#layer-track path.track"))
    wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#boat"))
    driver.find_element(By.ID, "cmd-pause").click()
    wait_for(lambda: get_state(port)["mode"] == "paused", 30.0, "paused")
    wait.until(lambda d: d.find_element(By.ID, "mode").text == "paused")
    time.sleep(3.0)  # the stop from cruise speed
    drift = drift_while(port, 6.0)
    progress = get_state(port)["progress"]
    driver.find_element(By.ID, "cmd-resume").click()
    wait_for(lambda: get_state(port)["mode"] == "running", 30.0, "running again")
    wait_for(lambda: get_state(port)["progress"] > progress + 0.05, 300.0, "progress resumed")

    state = get_state(port)
    assert state["mode"] == "running" and 0.0 < state["progress"] < 1.0
    assert state["swept_fraction"] > 0.0 and abs(state["cross_track_m"]) < 1.0
    assert state["health"]["teensy_bridge: link"]["level"] == "OK"
    swept = driver.find_element(By.ID, "v-swept").text
    assert swept.endswith("%") and float(swept.split()[0]) > 0.0
    events = driver.find_element(By.ID, "events").text
    assert "operator: pause" in events and "operator: resume" in events
    shot = tmp_path / "operator_page.png"
    driver.save_screenshot(str(shot))
    assert shot.stat().st_size > 10_000
    if os.environ.get("USV_SCREENSHOT"):
        shutil.copy(shot, os.environ["USV_SCREENSHOT"])
    errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors
    # The held position (the station's estimate) during the pause, in a 5 m/s wind.
    print(json.dumps({"pause_drift_m": round(drift, 3), "wind_mps": 5.0}))
    assert drift < 0.5
    assert proc.poll() is None
