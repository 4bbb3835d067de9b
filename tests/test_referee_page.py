"""The referee page end to end: the real server on 127.0.0.1, headless Chromium, the answers file on disk.

Also a script for the README screenshot:
``.venv/bin/python tests/test_referee_page.py --screenshot docs/img/referee-page.png``.
"""

from __future__ import annotations

import argparse
import json
import re
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from flask import Flask, jsonify, request
from socialdqn_referee.errors import StudyError
from socialdqn_referee.server import create_app, load_study, referee_order
from socialdqn_referee.study import FRAMES
from werkzeug.serving import make_server

ACTIONS = ["wait", "look", "wave", "handshake"]
EMOTIONS = ["no_face", "neutral", "positive", "negative"]
CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
CHROME_ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               "--no-first-run", "--disable-quic", "--window-size=1280,800"]
WAIT_S = 10
TIME_RE = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ")


# ---- a study folder, a live server, a browser --------------------------------------------------

def grey_frames(index: int) -> list[np.ndarray]:
    """8 grey 320x240 frames, a different brightness each, so a looping clip is visible."""
    return [np.full((240, 320), 40 + 8 * index + 22 * k, np.uint8) for k in range(FRAMES)]


def make_study(root: Path, n: int = 5, name: str = "pilot",
               frames: Callable[[int], list[np.ndarray]] = grey_frames) -> Path:
    """A study folder as `socialdqn referee export` writes it (docs/referee-study.md), by hand."""
    scenarios = []
    for i in range(n):
        sid = f"s{i + 1:03d}"
        folder = root / "frames" / sid
        folder.mkdir(parents=True)
        for k, frame in enumerate(frames(i)):
            assert cv2.imwrite(str(folder / f"{k}.png"), frame)
        action = ACTIONS[(2 + 3 * i) % 4]
        scenarios.append({
            "id": sid, "emotion": EMOTIONS[(i * 7 + 2) % 4], "action": action,
            "policies": {"recorded": action, "random": ACTIONS[i % 4]},
            "frames": [f"frames/{sid}/{k}.png" for k in range(FRAMES)],
            "bag": "bags/participant07", "run": "a1b2c3", "episode": 1 + i // 10, "step": i % 10,
            "stamps_ns": [1797180000000000000 + 10**8 * (i * FRAMES + k) for k in range(FRAMES)],
        })
    manifest = {"format": "socialdqn-referee-study/1", "name": name, "created": "2026-12-13T17:20:00Z", "seed": 0,
                "actions": ACTIONS, "emotion_classes": EMOTIONS, "policies": ["recorded", "random"],
                "scenarios": scenarios}
    (root / "manifest.json").write_text(json.dumps(manifest, indent=2))
    (root / "answers").mkdir()
    return root


class LiveServer:
    """The app under werkzeug's threaded server on a free port, in a daemon thread."""

    def __init__(self, app: Flask) -> None:
        self.server = make_server("127.0.0.1", 0, app, threaded=True)
        self.url = f"http://127.0.0.1:{self.server.port}/"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=5)


def start_chrome(profile: Path) -> Any:
    """Headless Chromium from Debian's packages; Selenium Manager is never asked to download."""
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.is_file()]
    if missing:
        pytest.fail(f"{' and '.join(missing)} missing: apt-get install chromium chromium-driver")
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = str(CHROMIUM)
    for arg in [*CHROME_ARGS, f"--user-data-dir={profile}"]:
        options.add_argument(arg)
    return webdriver.Chrome(options=options, service=Service(executable_path=str(CHROMEDRIVER)))


@pytest.fixture
def study(tmp_path: Path) -> Path:
    return make_study(tmp_path / "pilot")


@pytest.fixture
def live(study: Path) -> Iterator[LiveServer]:
    server = LiveServer(create_app(study))
    yield server
    server.close()


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    browser = start_chrome(tmp_path_factory.mktemp("chrome-profile"))
    yield browser
    browser.quit()


# ---- driving the page ----------------------------------------------------------------------------

def by(testid: str) -> tuple[str, str]:
    return ("css selector", f'[data-testid="{testid}"]')


def until(driver: Any, condition: Callable[[Any], Any], what: str) -> Any:
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, WAIT_S).until(condition, message=f"waited {WAIT_S} s for {what}")


def visible(driver: Any, testid: str) -> Any:
    from selenium.webdriver.support import expected_conditions as ec

    return until(driver, ec.visibility_of_element_located(by(testid)), f"{testid} to show")


def text_of(driver: Any, testid: str) -> str:
    return driver.find_element(*by(testid)).text


def at(driver: Any, position: int, total: int = 5) -> str:
    """Wait until the page shows scenario ``position`` (1-based); returns its id from the frame URL."""
    until(driver, lambda d: text_of(d, "progress") == f"{position} / {total}", f"progress {position} / {total}")
    match = re.search(r"/frames/(s\d+)/\d\.png$", driver.find_element(*by("frame")).get_attribute("src"))
    assert match, "the frame is not a scenario frame"
    return match.group(1)


def enter(driver: Any, url: str, name: str) -> None:
    driver.get(url)
    until(driver, lambda d: d.find_element("tag name", "body").get_attribute("data-ready") == "true", "page ready")
    field = driver.find_element(*by("name-input"))
    field.clear()
    field.send_keys(name)
    driver.find_element(*by("start-button")).click()


def keys(driver: Any, *pressed: str) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    ActionChains(driver).send_keys(*pressed).perform()


def other_action(shown: str, offset: int = 1) -> str:
    return ACTIONS[(ACTIONS.index(shown) + offset) % 4]


def shown_actions(study: Path) -> dict[str, str]:
    return {s["id"]: s["action"] for s in json.loads((study / "manifest.json").read_text())["scenarios"]}


def all_files(root: Path) -> set[Path]:
    return {p.relative_to(root) for p in root.rglob("*")}


# ---- browser tests -------------------------------------------------------------------------------

def test_full_session(driver: Any, live: LiveServer, study: Path, tmp_path: Path) -> None:
    from selenium.webdriver.common.keys import Keys

    shown = shown_actions(study)
    enter(driver, live.url, "alice")
    expected_order = referee_order(load_study(study), "alice")
    seen, votes = [], {}

    sid = at(driver, 1)  # clicks: acceptable
    assert text_of(driver, "action").lower() == shown[sid]
    seen.append(sid)
    driver.find_element(*by("acceptable")).click()
    votes[sid] = (True, None)

    sid = at(driver, 2)  # clicks: not acceptable, then a better action
    seen.append(sid)
    assert text_of(driver, "answered") == "1 answered"
    driver.find_element(*by("not-acceptable")).click()
    visible(driver, "better-panel")
    better = other_action(shown[sid])
    assert not driver.find_element(*by(f"better-{shown[sid]}")).is_displayed()  # only the other three
    driver.find_element(*by(f"better-{better}")).click()
    votes[sid] = (False, better)

    sid = at(driver, 3)  # keyboard: A
    seen.append(sid)
    driver.save_screenshot(str(tmp_path / "referee-page.png"))
    keys(driver, "a")
    votes[sid] = (True, None)

    sid = at(driver, 4)  # keyboard: N then the better action's number
    seen.append(sid)
    better = other_action(shown[sid], 2)
    keys(driver, "n")
    visible(driver, "better-panel")
    keys(driver, str(ACTIONS.index(better) + 1))
    votes[sid] = (False, better)

    sid = at(driver, 5)  # Backspace back to 4, which now becomes acceptable (overwritten), then 5 by keyboard
    keys(driver, Keys.BACKSPACE)
    assert at(driver, 4) == seen[3]
    assert "not acceptable" in text_of(driver, "status")  # the saved answer is shown
    driver.find_element(*by("acceptable")).click()
    votes[seen[3]] = (True, None)
    assert at(driver, 5) == sid
    seen.append(sid)
    keys(driver, "n", str(ACTIONS.index(other_action(shown[sid], 3)) + 1))
    votes[sid] = (False, other_action(shown[sid], 3))

    visible(driver, "finished-screen")
    assert "All 5 scenarios are answered" in text_of(driver, "finished-text")
    keys(driver, Keys.ARROW_LEFT)  # ← reviews the last one
    assert at(driver, 5) == sid
    assert seen == expected_order
    assert (tmp_path / "referee-page.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    loaded = driver.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert loaded and all(url.startswith(live.url) for url in loaded), loaded  # nothing from outside

    record = json.loads((study / "answers" / "alice.json").read_text())
    assert set(record) == {"format", "study", "referee", "order", "answers"}
    assert (record["format"], record["study"], record["referee"]) == ("socialdqn-referee-answers/1", "pilot", "alice")
    assert record["order"] == expected_order
    assert set(record["answers"]) == set(shown)
    for sid, (acceptable, better) in votes.items():
        answer = record["answers"][sid]
        assert set(answer) == {"acceptable", "better", "vote", "shown", "time"}
        assert (answer["acceptable"], answer["better"], answer["shown"]) == (acceptable, better, shown[sid])
        assert answer["vote"] == (shown[sid] if acceptable else better) and TIME_RE.fullmatch(answer["time"])
    assert [p.name for p in (study / "answers").iterdir()] == ["alice.json"]  # no temp files left


def test_resume_after_reload(driver: Any, live: LiveServer, study: Path) -> None:
    shown = shown_actions(study)
    enter(driver, live.url, "bob")
    order = referee_order(load_study(study), "bob")
    assert at(driver, 1) == order[0]
    keys(driver, "a")
    assert at(driver, 2) == order[1]
    keys(driver, "n", str(ACTIONS.index(other_action(shown[order[1]])) + 1))
    at(driver, 3)

    driver.refresh()
    visible(driver, "start-screen")
    enter(driver, live.url, "bob")
    assert at(driver, 3) == order[2]
    assert "resumed" in text_of(driver, "who") and text_of(driver, "answered") == "2 answered"
    record = json.loads((study / "answers" / "bob.json").read_text())
    assert record["order"] == order and list(record["answers"]) == order[:2]


@pytest.mark.parametrize("name", ["../../etc/x", "<script>alert(1)</script>", "<img src=x onerror=window.__xss=1>"])
def test_malicious_names_are_refused_and_shown_as_text(driver: Any, live: LiveServer, study: Path,
                                                      tmp_path: Path, name: str) -> None:
    before = all_files(tmp_path)
    enter(driver, live.url, name)
    error = visible(driver, "start-error")
    assert "Invalid referee name" in error.text and name in error.text  # the payload as text, not markup
    assert driver.find_element(*by("start-error")).find_elements("css selector", "*") == []
    assert driver.execute_script("return window.__xss === undefined ? null : window.__xss") is None
    assert not driver.find_element(*by("judge-screen")).is_displayed()
    assert all_files(tmp_path) == before and not list((study / "answers").iterdir())


def test_a_scenario_that_fails_to_load_takes_no_answer(driver: Any, study: Path) -> None:
    """A failed load leaves nothing to answer: before, the next key press answered the scenario still on
    screen again (overwriting it) and the page then skipped the one that failed."""
    app = create_app(study)
    order = referee_order(load_study(study), "gina")
    failing = {order[1]}

    @app.before_request
    def _fail_once() -> Any:  # the server briefly unreachable for one scenario
        sid = request.path.rsplit("/", 1)[-1]
        if request.path.startswith("/api/scenarios/") and sid in failing:
            failing.discard(sid)
            return jsonify(error="Service unavailable."), 503
        return None

    server = LiveServer(app)
    try:
        enter(driver, server.url, "gina")
        assert at(driver, 1) == order[0]
        keys(driver, "a")
        until(driver, lambda d: "Reload the page" in text_of(d, "status"), "the load error")
        keys(driver, "a", "n", "1")  # nothing on screen to answer
        record = json.loads((study / "answers" / "gina.json").read_text())
        assert list(record["answers"]) == [order[0]]
        first = record["answers"][order[0]]
        driver.refresh()
        enter(driver, server.url, "gina")
        assert at(driver, 2) == order[1]  # resumes at the one that failed
        assert json.loads((study / "answers" / "gina.json").read_text())["answers"] == {order[0]: first}
    finally:
        server.close()


# ---- the API, without a browser ------------------------------------------------------------------

@pytest.fixture
def client(study: Path) -> Any:
    return create_app(study).test_client()


def test_api_referees(client: Any, study: Path) -> None:
    for body in (b"not json", b"[]", b'{"name": 5}', b'{"name": ""}', b'{"name": "../../etc/x"}',
                 b'{"name": "alice\\n"}', b'{"name": "a' + b"b" * 32 + b'"}', b'{"name": "1abc"}'):
        response = client.post("/api/referees", data=body, content_type="application/json")
        assert response.status_code == 400, body
        assert response.get_json()["error"]
    started = client.post("/api/referees", json={"name": "carol"}).get_json()
    assert started["order"] == referee_order(load_study(study), "carol")
    assert sorted(started["order"]) == ["s001", "s002", "s003", "s004", "s005"]  # every scenario once
    assert (started["next"], started["total"], started["answers"], started["resumed"]) == (0, 5, {}, False)
    assert client.post("/api/referees", json={"name": "carol"}).get_json()["order"] == started["order"]
    assert referee_order(load_study(study), "carol") != referee_order(load_study(study), "dave")

    assert client.post("/api/referees", json={"name": "Alice"}).status_code == 200
    for path, body in (("/api/referees", {"name": "alice"}),
                       ("/api/answers", {"referee": "ALICE", "scenario": "s001", "acceptable": True})):
        response = client.post(path, json=body)
        assert response.status_code == 409 and "'Alice'" in response.get_json()["error"]
    assert sorted(p.name for p in (study / "answers").iterdir()) == ["Alice.json", "carol.json"]


def test_api_answers(client: Any, study: Path) -> None:
    shown = shown_actions(study)["s001"]
    better = other_action(shown)
    client.post("/api/referees", json={"name": "erin"})

    def post(**fields: Any) -> Any:
        return client.post("/api/answers", json={"referee": "erin", "scenario": "s001", **fields})

    assert client.post("/api/answers", data=b"{", content_type="application/json").status_code == 400
    assert post(scenario="s999", acceptable=True).status_code == 404
    assert post(scenario="../manifest", acceptable=True).status_code == 404
    assert post(referee="zed", acceptable=True).status_code == 404  # valid name, never started
    assert post(referee="../x", acceptable=True).status_code == 400
    for fields in ({"acceptable": "yes"}, {"acceptable": 1}, {}, {"acceptable": False},
                   {"acceptable": False, "better": shown}, {"acceptable": False, "better": "dance"},
                   {"acceptable": True, "better": better}):
        assert post(**fields).status_code == 400, fields
    assert "differ" in post(acceptable=False, better=shown).get_json()["error"]

    order = referee_order(load_study(study), "erin")
    assert post(acceptable=True).get_json() == {"referee": "erin", "answered": 1, "total": 5,
                                                "next": 1 if order[0] == "s001" else 0, "done": False}
    progress = post(acceptable=False, better=better).get_json()  # going back overwrites
    assert progress["answered"] == 1 and progress["total"] == 5 and not progress["done"]
    saved = json.loads((study / "answers" / "erin.json").read_text())["answers"]["s001"]
    assert (saved["acceptable"], saved["better"], saved["vote"], saved["shown"]) == (False, better, better, shown)


def test_api_answers_under_concurrent_requests(study: Path) -> None:
    app = create_app(study)
    app.test_client().post("/api/referees", json={"name": "fay"})
    codes: list[int] = []

    def answer(sid: str) -> None:
        codes.append(app.test_client().post("/api/answers", json={
            "referee": "fay", "scenario": sid, "acceptable": True}).status_code)

    threads = [threading.Thread(target=answer, args=(sid,)) for sid in shown_actions(study)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=10)
    assert codes == [200] * 5
    assert set(json.loads((study / "answers" / "fay.json").read_text())["answers"]) == set(shown_actions(study))


def test_api_takes_answers_from_its_own_page_only(client: Any, study: Path) -> None:
    """What another web page in the referee's browser could send: a simple (no preflight) POST, a POST
    from its origin, a request naming its host after DNS rebinding; and bodies that are too big or deep."""
    body = json.dumps({"name": "hana"})
    for content_type in ("text/plain", "application/x-www-form-urlencoded", None):
        response = client.post("/api/referees", data=body, content_type=content_type)
        assert response.status_code == 415 and "application/json" in response.get_json()["error"]
    response = client.post("/api/referees", json={"name": "hana"}, headers={"Origin": "http://evil.example"})
    assert response.status_code == 403 and "own page" in response.get_json()["error"]
    for host in ("evil.example", "evil.example:8080", "10.1.2.3:8080"):
        response = client.get("/api/study", headers={"Host": host})
        assert response.status_code == 403 and "loopback" in response.get_json()["error"], host
    assert client.post("/api/referees", data=b"[" * 20_000, content_type="application/json").status_code == 400
    big = json.dumps({"name": "hana", "pad": "x" * 100_000})
    assert client.post("/api/referees", data=big, content_type="application/json").status_code == 413
    assert not list((study / "answers").iterdir())  # none of them made a referee
    for host in ("localhost", "127.0.0.1:8080", "[::1]:8080"):  # the server's own names still work
        assert client.get("/api/study", headers={"Host": host}).status_code == 200, host
    own = client.post("/api/referees", json={"name": "hana"}, headers={"Origin": "http://localhost"})
    assert own.status_code == 200

    lab = create_app(study, host="0.0.0.0").test_client()  # served on a lab network: any host name, same origin
    assert lab.get("/api/study", headers={"Host": "lab-pc.local:8080"}).status_code == 200
    response = lab.post("/api/referees", json={"name": "hana"},
                        headers={"Host": "lab-pc.local:8080", "Origin": "http://evil.example"})
    assert response.status_code == 403


def test_answers_of_another_export_are_not_resumed(study: Path) -> None:
    """A study exported again under the same name has the same ids but shows other actions: a referee's
    file from the first export must not be resumed, as if they had judged these scenarios."""
    client = create_app(study).test_client()
    client.post("/api/referees", json={"name": "ida"})
    answered = client.post("/api/answers", json={"referee": "ida", "scenario": "s002", "acceptable": True})
    assert answered.status_code == 200
    manifest = json.loads((study / "manifest.json").read_text())
    manifest["scenarios"][1]["action"] = other_action(manifest["scenarios"][1]["action"])
    (study / "manifest.json").write_text(json.dumps(manifest))
    response = create_app(study).test_client().post("/api/referees", json={"name": "ida"})
    assert response.status_code == 409 and "'s002'" in response.get_json()["error"]


def test_api_scenarios_frames_and_page(client: Any, study: Path) -> None:
    scenario = client.get("/api/scenarios/s002").get_json()
    assert scenario == {"id": "s002", "emotion": EMOTIONS[1], "action": shown_actions(study)["s002"],
                        "frames": [f"/frames/s002/{k}.png" for k in range(8)]}  # no other policy's action
    for url in ("/api/scenarios/s999", "/api/scenarios/..%2Fmanifest.json", "/api/scenarios/manifest.json"):
        assert client.get(url).status_code == 404, url

    frame = client.get("/frames/s002/7.png")
    assert frame.status_code == 200 and frame.mimetype == "image/png"
    assert frame.data == (study / "frames" / "s002" / "7.png").read_bytes()
    for url in ("/frames/s002/8.png", "/frames/s002/-1.png", "/frames/s002/x.png", "/frames/s999/0.png",
                "/frames/..%2F..%2Fmanifest.json/0.png", "/frames/../manifest.json", "/frames/s002/0.json"):
        assert client.get(url).status_code == 404, url

    page = client.get("/")
    assert page.status_code == 200 and b"/static/referee.js" in page.data
    assert "script-src 'self'" in page.headers["Content-Security-Policy"]
    for asset in ("/static/referee.js", "/static/referee.css"):
        assert client.get(asset).status_code == 200
    assert client.get("/api/study").get_json() == {"name": "pilot", "actions": ACTIONS, "total": 5}


def test_bad_study_folders_fail_at_start(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="no manifest.json"):
        create_app(tmp_path)
    (tmp_path / "manifest.json").write_text("{")
    with pytest.raises(StudyError, match="not readable JSON"):
        create_app(tmp_path)
    study = make_study(tmp_path / "bad")
    manifest = json.loads((study / "manifest.json").read_text())
    manifest["scenarios"][0]["frames"][0] = "../../etc/passwd"
    (study / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(StudyError, match="leaves the study folder"):
        create_app(study)
    manifest["scenarios"][0]["frames"][0] = "frames/s001/0.png"
    manifest["scenarios"][1]["id"] = "x1"
    (study / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(StudyError, match="does not match"):
        create_app(study)


# ---- the README screenshot -----------------------------------------------------------------------

def photo_frames(index: int) -> list[np.ndarray]:
    """A person-like clip for the screenshot: scikit-image's astronaut, drifting a little per frame."""
    from skimage import data

    face = cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2GRAY)[0:300, 90:490]
    frames = []
    for k in range(FRAMES):
        shift = np.float32([[1, 0, 2 * k - 7], [0, 1, k % 3]])
        frames.append(cv2.resize(cv2.warpAffine(face, shift, (400, 300), borderMode=cv2.BORDER_REPLICATE),
                                 (320, 240), interpolation=cv2.INTER_AREA))
    return frames


def screenshot(out: Path) -> Path:
    """The page mid-session (scenario 12 of 100, 'Not acceptable' pressed), saved as a PNG at ``out``."""
    with tempfile.TemporaryDirectory() as tmp:
        study = make_study(Path(tmp) / "pilot", n=100, frames=photo_frames)
        app = create_app(study)
        api = app.test_client()
        order = api.post("/api/referees", json={"name": "alice"}).get_json()["order"]
        actions = shown_actions(study)
        for i, sid in enumerate(order[:11]):
            fields = {"acceptable": True} if i % 3 else {"acceptable": False, "better": other_action(actions[sid])}
            assert api.post("/api/answers", json={"referee": "alice", "scenario": sid, **fields}).status_code == 200
        server, driver = LiveServer(app), start_chrome(Path(tmp) / "chrome")
        try:  # an exact 1280x720 viewport, whatever the window decorations
            driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                                   {"width": 1280, "height": 720, "deviceScaleFactor": 1, "mobile": False})
            enter(driver, server.url, "alice")
            at(driver, 12, total=100)
            keys(driver, "n")
            visible(driver, "better-panel")
            until(driver, lambda d: d.execute_script(
                "const f = document.querySelector('[data-testid=frame]'); return f.complete && f.naturalWidth > 0"),
                "the frame to load")
            out.parent.mkdir(parents=True, exist_ok=True)
            assert driver.save_screenshot(str(out)), f"could not write {out}"
        finally:
            driver.quit()
            server.close()
    return out


if __name__ == "__main__":
    import logging

    logging.getLogger("werkzeug").setLevel(logging.WARNING)  # no line per frame request
    parser = argparse.ArgumentParser(description="Screenshot of the referee page for the README.")
    parser.add_argument("--screenshot", type=Path, required=True, metavar="PNG")
    print(screenshot(parser.parse_args().screenshot))
