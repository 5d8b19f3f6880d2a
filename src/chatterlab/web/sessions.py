"""Per-session state of the web app: a random token, a temporary folder, the user's current results.

Two people using one server never see each other's data: each browser gets its own token (an
HttpOnly cookie), each token its own folder below one temporary root, and every upload is written
there and nowhere else.  The store holds at most :data:`MAX_SESSIONS`; the least recently used one
is dropped (with its folder) when a new one comes, and everything goes when the server stops.
"""

from __future__ import annotations

import re
import secrets
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from chatterlab.errors import ConfigError

__all__ = ["Session", "SessionStore", "MAX_SESSIONS", "COOKIE"]

MAX_SESSIONS = 32
COOKIE = "chatterlab_session"
_TOKEN = re.compile(r"^[A-Za-z0-9_-]{20,64}$")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]")
_PART = re.compile(r"^[A-Za-z0-9_-]{1,40}$")


@dataclass(eq=False)
class Session:
    """One user's folder and results.

    Attributes
    ----------
    token : str
        The session's random id (the cookie's value).
    folder : Path
        Its temporary folder: uploads and exports are written here only.
    state : dict
        The current inputs and results by name (``"frf"``, ``"frf_lobes"``, ``"model"``, …).
    used_s : float
        When it was last used (``time.monotonic``, s): the least recent goes first.
    """

    token: str
    folder: Path
    state: dict = field(default_factory=dict)
    used_s: float = field(default_factory=time.monotonic)

    def upload_path(self, name: str, *, part: str = "") -> Path:
        """Where an uploaded file called ``name`` is kept: its base name, made safe, in the folder —
        or in its subfolder ``part`` (a word), so that files of one name for different inputs (the
        channels of a tool tip) do not replace each other."""
        base = _UNSAFE.sub("_", Path(name.replace("\\", "/")).name).lstrip(".")
        if not base:
            raise ConfigError(f"file: {name!r} is not a usable file name")
        if part:
            if not _PART.match(part):
                raise ConfigError(f"file: {part!r} is not a usable folder name")
            return self.folder / part / base
        return self.folder / base

    def user_terms(self, message: str) -> str:
        """``message`` with the session folder (and its subfolders) left out, so that a file is named
        as the user named it."""
        within = re.compile(re.escape(f"{self.folder}/") + r"(?:[A-Za-z0-9_-]{1,40}/)?")  # a part, see upload_path
        return within.sub("", message).replace(str(self.folder), "")


class SessionStore:
    """The sessions of one server, each in a folder below a private temporary root."""

    def __init__(self, max_sessions: int = MAX_SESSIONS) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="chatterlab-web-"))
        self.max_sessions = max_sessions
        self._sessions: dict[str, Session] = {}
        self._lock = threading.Lock()

    def get(self, token: str | None) -> Session:
        """The session of ``token``, or a new one when it is unknown (or absent, or malformed)."""
        with self._lock:
            session = self._sessions.get(token or "") if token and _TOKEN.match(token) else None
            if session is None:
                session = self._new()
            session.used_s = time.monotonic()
            return session

    def _new(self) -> Session:
        if len(self._sessions) >= self.max_sessions:
            oldest = min(self._sessions.values(), key=lambda s: s.used_s)
            del self._sessions[oldest.token]
            shutil.rmtree(oldest.folder, ignore_errors=True)
        token = secrets.token_urlsafe(24)
        folder = self.root / token
        folder.mkdir(mode=0o700)
        session = Session(token, folder)
        self._sessions[token] = session
        return session

    def close(self) -> None:
        """Remove every session and the temporary root."""
        with self._lock:
            self._sessions.clear()
            shutil.rmtree(self.root, ignore_errors=True)
