"""One qi session to NAOqi that reconnects with backoff and re-subscribes its ALMemory events.

NAOqi 2.5 listens on ``tcp://IP:9559`` without authentication; 2.9 on ``tcps://IP:9503`` with user
``nao`` and a password sent by a client authenticator. The password is held here only, and every
message this module produces passes through :meth:`NaoqiLink.redact`.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable
from typing import Any

PORTS = {"2.5": ("tcp", 9559), "2.9": ("tcps", 9503)}


class NotConnected(RuntimeError):
    """NAOqi cannot be reached right now (the link is reconnecting)."""


class SetupFailed(RuntimeError):
    """Connected, but what the node does with a new connection failed (e.g. a camera subscription)."""


def naoqi_url(robot_ip: str, version: str, url: str = "") -> str:
    """The explicit ``url``, or the default endpoint of ``version`` on ``robot_ip``."""
    if url:
        return url
    if version not in PORTS:
        raise ValueError(f"naoqi_version must be one of {tuple(PORTS)}, not {version!r}")
    scheme, port = PORTS[version]
    return f"{scheme}://{robot_ip}:{port}"


class Backoff:
    """Reconnection delays: ``initial_s``, doubling up to ``max_s``; reset after a success."""

    def __init__(self, initial_s: float = 0.5, max_s: float = 10.0) -> None:
        self.initial_s, self.max_s = initial_s, max_s
        self.delay_s = initial_s

    def next(self) -> float:
        delay, self.delay_s = self.delay_s, min(self.delay_s * 2, self.max_s)
        return delay

    def reset(self) -> None:
        self.delay_s = self.initial_s


class _Authenticator:
    """libqi's client authenticator protocol (NAOqi 2.9): the credentials go in the first message."""

    def __init__(self, user: str, password: str) -> None:
        self._data = {"user": user, "token": password}

    def initialAuthData(self) -> dict[str, str]:  # noqa: N802 - the name libqi calls
        return dict(self._data)


class AuthenticatorFactory:
    def __init__(self, user: str, password: str) -> None:
        self._user, self._password = user, password

    def newAuthenticator(self) -> _Authenticator:  # noqa: N802 - the name libqi calls
        return _Authenticator(self._user, self._password)

    def __repr__(self) -> str:
        return f"AuthenticatorFactory(user={self._user!r}, password=***)"


class NaoqiLink:
    """Connect, keep the connection, hand out service proxies; ``on_event(key, value)`` runs on qi threads."""

    def __init__(self, url: str, user: str, password: str, event_keys: list[str],
                 on_event: Callable[[str, Any], None], on_connected: Callable[[], None],
                 log: Callable[[str, str], None], backoff: Backoff | None = None) -> None:
        self.url = url
        self.user = user
        self._password = password
        self.event_keys = event_keys
        self.on_event = on_event
        self.on_connected = on_connected
        self.log = log  # (level, message), messages already redacted
        self.backoff = backoff or Backoff()
        self.session: Any = None
        self.subscribers: list[Any] = []
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.connected = threading.Event()  # a session is up: service() works
        self.ready = threading.Event()  # ... and on_connected has finished with it: the robot may be used
        self.thread: threading.Thread | None = None
        self.drops = 0

    def redact(self, text: str) -> str:
        return text.replace(self._password, "***") if self._password else text

    def start(self) -> None:
        self.thread = threading.Thread(target=self._keep_connected, name="naoqi-link", daemon=True)
        self.thread.start()

    def _keep_connected(self) -> None:
        while not self.stopping.is_set():
            if self.connected.is_set():
                self.stopping.wait(0.2)
                continue
            try:
                self._connect()
            except Exception as error:  # noqa: BLE001 - qi raises RuntimeError for every failure
                delay = self.backoff.next()
                why = str(error) if isinstance(error, SetupFailed) else f"unreachable ({error})"
                self.log("warn", self.redact(f"NAOqi at {self.url} {why}; retrying in {delay:.1f} s"))
                self.stopping.wait(delay)
                continue
            self.backoff.reset()

    def _connect(self) -> None:
        import qi

        qi.logging.setLevel(qi.logging.ERROR)  # libqi's info lines would drown the node's log; we log failures
        with self.lock:  # the lost session: closed here, on this thread, never inside one of its own callbacks
            old, self.session, self.subscribers = self.session, None, []
        if old is not None:
            with contextlib.suppress(RuntimeError):
                old.close()
        session = qi.Session()
        if self.url.startswith("tcps://"):
            session.setClientAuthenticatorFactory(AuthenticatorFactory(self.user, self._password))
        session.connect(self.url)
        memory = session.service("ALMemory")
        subscribers = []
        for key in self.event_keys:
            subscriber = memory.subscriber(key)
            subscriber.signal.connect(lambda value, key=key: self.on_event(key, value))
            subscribers.append(subscriber)  # kept alive: a dropped subscriber stops its events
        # bound to its session: a closed old one's late signal must not break the new connection
        session.disconnected.connect(lambda reason="", session=session: self._on_disconnected(session, reason))
        with self.lock:
            self.session, self.subscribers = session, subscribers
        self.connected.set()
        try:
            self.on_connected()
        except Exception as error:  # noqa: BLE001
            self.mark_broken(f"setup after connecting failed: {error}")
            raise SetupFailed(f"setup after connecting failed: {error}") from error  # retried with backoff
        with self.lock:  # unless it was lost while being set up
            if not self.connected.is_set():
                return
            self.ready.set()
        self.log("info", f"connected to NAOqi at {self.url}")  # and set up: commands are accepted from now on

    def _on_disconnected(self, session: Any, reason: Any = "") -> None:
        with self.lock:
            current = session is self.session
        if current:
            self.mark_broken(f"disconnected ({reason})")

    def mark_broken(self, why: str) -> None:
        """Called on a failed call or a disconnection: the keeper thread reconnects with backoff."""
        with self.lock:
            if not self.connected.is_set():
                return
            self.ready.clear()
            self.connected.clear()
        self.drops += 1
        self.log("error", self.redact(f"NAOqi connection lost: {why}; reconnecting"))

    def note_failure(self, error: Exception) -> None:
        """A call failed: if the session is gone with it, reconnect (a remote error alone is not a drop)."""
        with self.lock:
            session = self.session
        try:
            alive = session is not None and session.isConnected()
        except RuntimeError:
            alive = False
        if not alive:
            self.mark_broken(str(error))

    def service(self, name: str) -> Any:
        with self.lock:
            session = self.session
        if session is None or not self.connected.is_set():
            raise NotConnected(f"NAOqi at {self.url} is not connected")
        try:
            return session.service(name)
        except RuntimeError as error:
            if not session.isConnected():
                self.mark_broken(str(error))
                raise NotConnected(self.redact(f"NAOqi at {self.url} is not connected")) from error
            raise

    def has_service(self, name: str) -> bool:
        with self.lock:
            session = self.session
        try:
            return session is not None and any(s["name"] == name for s in session.services())
        except RuntimeError:
            return False

    def close(self) -> None:
        self.stopping.set()
        if self.thread is not None:
            self.thread.join(5)
        with self.lock:
            session, self.session, self.subscribers = self.session, None, []
        self.ready.clear()
        self.connected.clear()
        if session is not None:
            with contextlib.suppress(RuntimeError):
                session.close()
