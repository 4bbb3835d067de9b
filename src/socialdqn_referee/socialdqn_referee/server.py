"""The referee web page (``socialdqn referee serve``): one JSON API and one static page.

Every answer is written to ``answers/<referee>.json`` at once (temp file + ``os.replace``, under a
lock), so a closed page or a killed server loses nothing and a referee resumes at their first
unanswered scenario. Nothing from a request reaches a path before it has been checked against the
documented name regex or the manifest's scenario ids. Another web page open in a referee's browser
cannot vote: the API takes only JSON bodies (a cross-origin JSON POST needs a preflight this server
never grants), refuses a POST from another origin, and, served on a loopback address, any request
naming another host (a DNS-rebinding page).
"""

from __future__ import annotations

import argparse
import json
import random
import threading
import urllib.parse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flask import Flask, Response, abort, jsonify, request, send_from_directory
from socialdqn_common.state import FRAMES

from socialdqn_referee.study import (
    ANSWERS_FORMAT,
    NAME_RULE,
    REFEREE_NAME,
    load_manifest,
    now_utc,
    write_json_atomic,
)

WEB = Path(__file__).with_name("web")
LOOPBACK_HOSTS = frozenset({"127.0.0.1", "localhost", "::1"})
MAX_BODY_BYTES = 64 * 1024  # an answer is about 100 bytes


class ApiError(Exception):
    """A request the API refuses: the HTTP status and a message the page shows (as text)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


@dataclass(frozen=True)
class Study:
    """The parts of manifest.json the page needs; ``scenarios`` keeps the manifest's order."""

    root: Path
    name: str
    actions: tuple[str, ...]
    scenarios: dict[str, dict[str, Any]]

    @property
    def answers_dir(self) -> Path:
        return self.root / "answers"


def load_study(root: Path) -> Study:
    """The checked manifest (``study.load_manifest``) as the page needs it; raises StudyError."""
    manifest = load_manifest(root)
    return Study(Path(root).resolve(), manifest["name"], tuple(manifest["actions"]),
                 {scenario["id"]: scenario for scenario in manifest["scenarios"]})


def referee_order(study: Study, referee: str) -> list[str]:
    """This referee's shuffled order: the same for the same study and name on every machine."""
    order = list(study.scenarios)
    random.Random(f"{study.name}/{referee}").shuffle(order)
    return order


def first_unanswered(record: dict[str, Any]) -> int:
    """Index in ``order`` where the referee resumes; ``len(order)`` once everything is answered."""
    return next((i for i, sid in enumerate(record["order"]) if sid not in record["answers"]), len(record["order"]))


def progress(record: dict[str, Any]) -> dict[str, Any]:
    """What the page needs to show where the referee stands."""
    total = len(record["order"])
    answered = sum(sid in record["answers"] for sid in record["order"])
    return {"answered": answered, "total": total, "next": first_unanswered(record), "done": answered == total}


class Answers:
    """The answers folder: name checks, one file per referee, writes serialised by one lock."""

    def __init__(self, study: Study) -> None:
        self.study = study
        self.lock = threading.Lock()

    def path(self, referee: Any) -> Path:
        """The referee's file, after the name passed the regex and no other-case file claims it."""
        if not isinstance(referee, str):
            raise ApiError(400, f"The referee name must be a string: {NAME_RULE}.")
        if not REFEREE_NAME.fullmatch(referee):
            raise ApiError(400, f"Invalid referee name {referee[:80]!r}: use {NAME_RULE}.")
        folder = self.study.answers_dir
        if folder.is_dir():
            for existing in folder.glob("*.json"):
                if existing.stem.lower() == referee.lower() and existing.stem != referee:
                    raise ApiError(409, f"The name {referee!r} is too close to the existing referee "
                                        f"{existing.stem!r} (names differ only in case); choose another name.")
        return folder / f"{referee}.json"

    def _read(self, path: Path, referee: str) -> dict[str, Any]:
        """A saved file, refused (409) if it does not belong to this study's scenarios."""
        try:
            record = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise ApiError(409, f"The answers file of {referee!r} is unreadable ({error}).") from error
        if (not isinstance(record, dict) or record.get("format") != ANSWERS_FORMAT
                or record.get("study") != self.study.name or record.get("referee") != referee
                or not isinstance(record.get("answers"), dict) or not isinstance(record.get("order"), list)):
            raise ApiError(409, f"The answers file of {referee!r} is not an answers file of study "
                                f"{self.study.name!r}.")
        if sorted(record["order"]) != sorted(self.study.scenarios):
            raise ApiError(409, f"The saved order of {referee!r} does not match this study's scenarios.")
        other = [sid for sid, answer in record["answers"].items()
                 if not isinstance(answer, dict) or sid not in self.study.scenarios
                 or answer.get("shown") != self.study.scenarios[sid]["action"]]
        if other:  # a study of the same name exported again, or from other bags: same ids, other scenarios
            raise ApiError(409, f"The answers file of {referee!r} judged other actions than this study shows "
                                f"(scenario {other[0]!r}): it belongs to another study of the same name.")
        return record

    def start(self, referee: Any) -> tuple[dict[str, Any], bool]:
        """Create or resume a referee; returns the record and whether it already existed."""
        with self.lock:
            path = self.path(referee)
            if path.is_file():
                return self._read(path, referee), True
            record = {"format": ANSWERS_FORMAT, "study": self.study.name, "referee": referee,
                      "order": referee_order(self.study, referee), "answers": {}}
            path.parent.mkdir(exist_ok=True)
            write_json_atomic(path, record)
            return record, False

    def answer(self, body: dict[str, Any]) -> dict[str, Any]:
        """Check one answer against the manifest and save it (overwriting an earlier one)."""
        referee, sid = body.get("referee"), body.get("scenario")
        acceptable, better = body.get("acceptable"), body.get("better")
        path = self.path(referee)
        if not isinstance(sid, str) or sid not in self.study.scenarios:
            raise ApiError(404, f"Unknown scenario {str(sid)[:40]!r}.")
        if not isinstance(acceptable, bool):
            raise ApiError(400, "acceptable must be true or false.")
        shown = self.study.scenarios[sid]["action"]
        if acceptable and better is not None:
            raise ApiError(400, "better must be null when the action is acceptable.")
        if not acceptable:
            if better not in self.study.actions:
                raise ApiError(400, f"better must be one of {list(self.study.actions)} when not acceptable.")
            if better == shown:
                raise ApiError(400, f"better must differ from the action shown ({shown}).")
        with self.lock:
            if not path.is_file():
                raise ApiError(404, f"No referee {referee!r}; enter the name on the start page first.")
            record = self._read(path, referee)
            record["answers"][sid] = {"acceptable": acceptable, "better": better,
                                      "vote": shown if acceptable else better, "shown": shown, "time": now_utc()}
            write_json_atomic(path, record)
            return record


def _json_body() -> dict[str, Any]:
    if not request.is_json:
        raise ApiError(415, "The request body must be JSON (Content-Type: application/json).")
    try:
        body = request.get_json(silent=True)
    except RecursionError:  # nested deeper than the parser recurses
        body = None
    if not isinstance(body, dict):
        raise ApiError(400, "The request body must be a JSON object.")
    return body


def _hostname(host: str) -> str:
    """``127.0.0.1:8080`` -> ``127.0.0.1``, ``[::1]:8080`` -> ``::1``."""
    return urllib.parse.urlsplit(f"//{host}").hostname or ""


def create_app(study_dir: Path, host: str = "127.0.0.1") -> Flask:
    """The Flask app for one study folder served on ``host``; raises StudyError at once if the folder is
    unusable."""
    study = load_study(Path(study_dir))
    answers = Answers(study)
    app = Flask(__name__, static_folder=str(WEB), static_url_path="/static")
    app.config["study"] = study
    app.config["MAX_CONTENT_LENGTH"] = MAX_BODY_BYTES
    loopback = _hostname(host) in LOOPBACK_HOSTS or host in LOOPBACK_HOSTS

    @app.errorhandler(ApiError)
    def _api_error(error: ApiError) -> tuple[Response, int]:
        return jsonify(error=error.message), error.status

    @app.before_request
    def _same_origin() -> None:
        if loopback and _hostname(request.host) not in LOOPBACK_HOSTS:
            raise ApiError(403, f"Served on {host}, this server answers only requests to a loopback name, "
                                f"not to {request.host[:80]!r}.")
        origin = request.headers.get("Origin")
        if request.method == "POST" and origin is not None and origin != request.host_url.rstrip("/"):
            raise ApiError(403, "Answers are taken from this server's own page only.")

    @app.after_request
    def _headers(response: Response) -> Response:
        # Only this server's own files run or load; no inline script, no framing.
        response.headers["Content-Security-Policy"] = (
            "default-src 'self'; img-src 'self'; script-src 'self'; style-src 'self'; "
            "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'")
        response.headers["X-Content-Type-Options"] = "nosniff"
        response.headers["Referrer-Policy"] = "no-referrer"
        if request.path.startswith("/api/"):
            response.headers["Cache-Control"] = "no-store"
        return response

    @app.get("/")
    def _index() -> Response:
        return send_from_directory(WEB, "index.html")

    @app.get("/api/study")
    def _study() -> Response:
        return jsonify(name=study.name, actions=list(study.actions), total=len(study.scenarios))

    @app.post("/api/referees")
    def _referee() -> Response:
        record, resumed = answers.start(_json_body().get("name"))
        return jsonify(referee=record["referee"], study=study.name, actions=list(study.actions),
                       order=record["order"], answers=record["answers"], resumed=resumed, **progress(record))

    @app.get("/api/scenarios/<sid>")
    def _scenario(sid: str) -> Response:
        scenario = study.scenarios.get(sid)
        if scenario is None:
            raise ApiError(404, "Unknown scenario.")
        # Only what referees see: never the other policies' actions.
        return jsonify(id=sid, emotion=scenario["emotion"], action=scenario["action"],
                       frames=[f"/frames/{sid}/{k}.png" for k in range(FRAMES)])

    @app.post("/api/answers")
    def _answer() -> Response:
        record = answers.answer(_json_body())
        return jsonify(referee=record["referee"], **progress(record))

    @app.get("/frames/<sid>/<int:k>.png")
    def _frame(sid: str, k: int) -> Response:
        scenario = study.scenarios.get(sid)
        if scenario is None or not 0 <= k < FRAMES:
            abort(404)
        # Frames never change, so the 1-second loop plays from the browser's cache.
        return send_from_directory(study.root, scenario["frames"][k], mimetype="image/png", max_age=3600)

    return app


def serve(study_dir: Path, host: str = "127.0.0.1", port: int = 8080) -> None:
    """Serve the page until Ctrl-C; several referees may use it at the same time."""
    from werkzeug.serving import make_server

    app = create_app(Path(study_dir), host)
    server = make_server(host, port, app, threaded=True)
    study: Study = app.config["study"]
    shown = f"[{host}]" if ":" in host else host
    print(f"referee study {study.name!r} ({len(study.scenarios)} scenarios): http://{shown}:{server.port}/", flush=True)
    print(f"answers are saved in {study.answers_dir}; Ctrl-C stops the server", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()


def main(argv: list[str] | None = None) -> None:
    """``python -m socialdqn_referee.server STUDY`` (the same as ``socialdqn referee serve``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8080)
    args = parser.parse_args(argv)
    serve(Path(args.study), host=args.host, port=args.port)


if __name__ == "__main__":
    main()
