"""The live meshcat view: a server on localhost, and a run streamed to it in real time.

:class:`MeshcatServer` starts meshcat's own server (``python -m
meshcat.servers.zmqserver``: a ZeroMQ socket for drawing commands and a web page
with a websocket, both on 127.0.0.1) in its own process group, and stops the
whole group on :meth:`MeshcatServer.close`, at interpreter exit, and - through
:func:`stream` - on SIGINT or SIGTERM. :class:`LiveView` either starts one or
connects to a running server at a ZeroMQ URL, which it probes first with a
timeout, so an unreachable server is reported with its URL instead of blocking.

:func:`stream` draws a run frame by frame, paced so that run time ``t`` shows at
wall time ``t / speed`` after the start; a frame that is already late by more
than one frame interval is dropped (the last one never is), so a slow browser
or machine does not slow the replay down.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import logging
import math
import os
import re
import select
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, cast

import numpy as np

from furuta_pin.errors import FurutaError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.viz.scene import FurutaScene, SceneStyle, import_meshcat
from furuta_pin.viz.trajectory import Sample, Trajectory

__all__ = [
    "LiveView",
    "MeshcatConnectionError",
    "MeshcatServer",
    "frame_schedule",
    "hold",
    "probe_server",
    "stream",
]

_log = logging.getLogger(__name__)

_ZMQ_URL_RE = re.compile(r"^(tcp://[^\s:/]+:\d{1,5}|ipc://\S+)$")


class MeshcatConnectionError(FurutaError, ConnectionError):
    """A meshcat server cannot be started or reached."""


class MeshcatServer:
    """meshcat's server in a child process group on localhost.

    Args:
        timeout: how long to wait for the server to report its URLs [s].

    Attributes:
        zmq_url: where drawing commands go (``tcp://127.0.0.1:PORT``).
        web_url: the page to open in a browser.
        pid: the server's process id (also its process group id).

    Raises:
        MeshcatConnectionError: the server did not start in time.
    """

    def __init__(self, timeout: float = 20.0) -> None:
        import_meshcat()
        env = dict(os.environ)
        # meshcat's own launcher does the same, so that the child finds meshcat even when
        # it was put on sys.path by hand.
        site = str(Path(cast(str, import_meshcat().__file__)).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (site, env.get("PYTHONPATH", "")) if p)
        self._proc: subprocess.Popen[bytes] | None = subprocess.Popen(
            [sys.executable, "-u", "-m", "meshcat.servers.zmqserver"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
            start_new_session=True,  # its own process group: killed as a whole, spared a terminal's ^C
        )
        self.pid = self._proc.pid
        self._drainer: threading.Thread | None = None
        atexit.register(self.close)
        try:
            urls = self._read_urls(timeout)
        except BaseException:
            self.close()
            raise
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]
        # Keep draining its stdout, so that the server never blocks on a full pipe; the
        # thread ends at the pipe's end of file, when the server is gone, and closes it.
        self._drainer = threading.Thread(
            target=self._drain, args=(self._proc,), name="meshcat-server-stdout", daemon=True
        )
        self._drainer.start()
        _log.info("meshcat server pid %d: %s (web %s)", self.pid, self.zmq_url, self.web_url)

    def _read_urls(self, timeout: float) -> dict[str, str]:
        """Read ``zmq_url=...`` and ``web_url=...`` from the server's stdout.

        Unbuffered reads: a buffered ``readline`` could hold the second line while
        ``select`` waits for more.
        """
        assert self._proc is not None and self._proc.stdout is not None
        fd = self._proc.stdout.fileno()
        urls: dict[str, str] = {}
        text = b""
        deadline = time.monotonic() + timeout
        while len(urls) < 2:
            left = deadline - time.monotonic()
            if left <= 0.0:
                raise MeshcatConnectionError(
                    f"the meshcat server did not report its URLs within {timeout:g} s"
                )
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                self._proc.wait(timeout=1.0)
                raise MeshcatConnectionError(
                    f"the meshcat server exited with status {self._proc.returncode} before it was ready"
                )
            text += chunk
            *lines, text = text.split(b"\n")
            for line in lines:
                key, sep, value = line.decode("utf-8", "replace").strip().partition("=")
                if sep and key in ("zmq_url", "web_url"):
                    urls[key] = value
        return urls

    @staticmethod
    def _drain(proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        fd = proc.stdout.fileno()
        with contextlib.suppress(OSError, ValueError):
            while chunk := os.read(fd, 4096):
                _log.debug("meshcat server: %s", chunk.decode("utf-8", "replace").rstrip())
        proc.stdout.close()

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self._proc is not None and self._proc.poll() is None

    def close(self, timeout: float = 3.0) -> None:
        """Stop the server and every process of its group (SIGTERM, then SIGKILL); idempotent."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        atexit.unregister(self.close)
        for sig in (signal.SIGTERM, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, sig)
            try:
                proc.wait(timeout=timeout)
                break
            except subprocess.TimeoutExpired:
                continue
        drainer = self._drainer
        if drainer is None and proc.stdout is not None:
            proc.stdout.close()  # not handed to the drain thread yet
        elif drainer is not None:
            drainer.join(timeout)
        _log.info("meshcat server pid %d stopped", proc.pid)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def probe_server(zmq_url: str, timeout: float = 5.0) -> str:
    """Ask a meshcat server for its web URL, giving up after ``timeout`` seconds.

    Raises:
        MeshcatConnectionError: the URL is malformed or nothing answers there.
    """
    if not _ZMQ_URL_RE.match(zmq_url):
        raise MeshcatConnectionError(
            f"meshcat ZeroMQ URL {zmq_url!r} is malformed; expected the form tcp://127.0.0.1:6000"
        )
    import zmq  # a dependency of meshcat

    sock: zmq.Socket[bytes] = zmq.Context.instance().socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        if not sock.poll(int(1000 * timeout)):
            raise MeshcatConnectionError(
                f"cannot reach a meshcat server at {zmq_url}: no answer within {timeout:g} s "
                "(start one with `meshcat-server`, or drop --zmq-url to start one here)"
            )
        return sock.recv().decode("utf-8")
    except zmq.ZMQError as exc:
        raise MeshcatConnectionError(f"cannot reach a meshcat server at {zmq_url}: {exc}") from None
    finally:
        sock.close(linger=0)


def _closing_window(zmq_url: str) -> Any:
    """meshcat's ``ViewerWindow`` on ``zmq_url`` that closes each REQ socket it replaces.

    Given a URL, meshcat's window connects, asks the server its web URL, and connects again,
    dropping the first socket unclosed (a ``ResourceWarning`` when it is collected); this one
    closes it, so that :meth:`LiveView.close` leaves no socket open.
    """
    from meshcat.visualizer import ViewerWindow

    class _ClosingWindow(ViewerWindow):  # type: ignore[misc]  # meshcat is untyped
        def connect_zmq(self) -> None:
            previous = getattr(self, "zmq_socket", None)
            super().connect_zmq()
            if previous is not None:
                previous.close(linger=0)

    return _ClosingWindow(zmq_url=zmq_url, start_server=False, server_args=[])


class LiveView:
    """A meshcat viewer on a server of our own, or on a running one.

    Args:
        zmq_url: a running server's ZeroMQ URL; None starts a server on localhost.
        timeout: how long to wait for the server [s].

    Attributes:
        viewer: the ``meshcat.Visualizer``.
        web_url: the page to open in a browser.
        zmq_url: the server's ZeroMQ URL.
        server: the server started here, or None.
    """

    def __init__(self, zmq_url: str | None = None, *, timeout: float = 5.0) -> None:
        mc = import_meshcat()
        self.server: MeshcatServer | None = None
        if zmq_url is None:
            self.server = MeshcatServer(timeout=max(timeout, 20.0))
            zmq_url = self.server.zmq_url
        try:
            probe_server(zmq_url, timeout)
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
                self.viewer = mc.Visualizer(window=_closing_window(zmq_url))
        except BaseException:
            self.close()
            raise
        self.zmq_url = zmq_url
        self.web_url: str = self.viewer.url()

    def wait_for_browser(self) -> None:
        """Block until a browser has the page open."""
        self.viewer.wait()

    def close(self) -> None:
        """Drop the connection and stop the server started here (if any); idempotent."""
        viewer = getattr(self, "viewer", None)
        if viewer is not None:
            with contextlib.suppress(Exception):
                viewer.window.zmq_socket.close(linger=0)
            self.viewer = None
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def frame_schedule(times: np.ndarray, speed: float) -> np.ndarray:
    """Wall-clock offsets [s] at which the frames at run ``times`` are due: ``(t - t0) / speed``."""
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed must be a positive number, got {speed}")
    times = np.asarray(times, dtype=float)
    out: np.ndarray = (times - times[0]) / speed
    return out


@contextlib.contextmanager
def _sigterm_as_exit() -> Iterator[None]:
    """Turn SIGTERM into SystemExit while streaming, so that the server is stopped on the way out."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _samples(source: Any, fps: float) -> tuple[Iterable[Sample], float | None]:
    """The frames of a source and a torque hint: a whole log is resampled at ``fps``."""
    if isinstance(source, Iterator):
        return (
            Sample(float(s.t), np.asarray(s.x, float), getattr(s, "tau", None), getattr(s, "mode", None))
            for s in source
        ), None
    traj = Trajectory.from_log(source)
    hint = None if traj.tau is None else float(np.max(np.abs(traj.tau))) or None
    return traj.samples(traj.frame_times(fps)), hint


def stream(
    model: FurutaModel,
    source: Any,
    *,
    speed: float = 1.0,
    zmq_url: str | None = None,
    view: LiveView | None = None,
    fps: float = 30.0,
    style: SceneStyle | None = None,
    on_ready: Callable[[LiveView], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """Draw a run in a live meshcat view at ``speed`` times real time.

    Args:
        model: the rig's model.
        source: a whole run (a :class:`~furuta_pin.viz.trajectory.Trajectory` or the
            simulator's log), drawn at ``fps`` frames per second of run time; or an
            iterator of samples (objects with ``t``, ``x`` and optional ``tau``,
            ``mode``), each drawn as it comes.
        speed: run seconds per wall-clock second.
        zmq_url: a running server to use (ignored when ``view`` is given); None starts one.
        view: an open view to draw in (left open); None opens one and closes it at the end.
        fps: frames per second of run time, for a whole run.
        style: what to draw.
        on_ready: called with the view once the scene is drawn, before the first frame
            (the CLI prints the URL there).
        clock: wall clock [s] (for tests).
        sleep: sleep function (for tests).

    Returns:
        The number of frames drawn.

    Raises:
        MeshcatConnectionError: the server cannot be started or reached.
    """
    frame_schedule(np.zeros(1), speed)  # validates speed
    samples, hint = _samples(source, fps)
    own = view is None
    with _sigterm_as_exit():
        if view is None:
            view = LiveView(zmq_url)
        try:
            scene = FurutaScene(model, view.viewer, style, torque_hint=hint)
            if on_ready is not None:
                on_ready(view)
            shown = 0
            start = None
            t0 = 0.0
            interval = 1.0 / (fps * speed)
            pending: Sample | None = None
            for sample in samples:
                now = clock()
                if start is None:
                    start, t0 = now, sample.t
                due = start + (sample.t - t0) / speed
                if now > due + interval:
                    pending = sample  # late: skip, but keep it in case it is the last one
                    continue
                if now < due:
                    sleep(due - now)
                scene.show(sample)
                shown += 1
                pending = None
            if pending is not None:
                scene.show(pending)
                shown += 1
            _log.info("streamed %d frames at speed %g to %s", shown, speed, view.web_url)
            return shown
        finally:
            if own:
                view.close()


def hold(
    view: LiveView,
    replay: Callable[[], object],
    *,
    timeout: float | None = None,
    stdin: Any = None,
    poll: float = 0.25,
    clock: Callable[[], float] = time.monotonic,
) -> str:
    """Keep a view and its server up after a run, replaying on request, until told to stop.

    A line on ``stdin`` (Enter, when it is a terminal) draws the run again; the hold ends
    after ``timeout`` seconds, when the server exits, or with Ctrl-C / SIGTERM (raised to
    the caller as ``KeyboardInterrupt`` / ``SystemExit``). A ``stdin`` that is no terminal
    is not read (a pipe at its end would end nothing), so then only the timeout or a
    signal ends the hold.

    Args:
        view: the open view.
        replay: draws the run again.
        timeout: how long to stay up [s]; None: until a signal.
        stdin: where replay requests come from (default ``sys.stdin``).
        poll: how often the server and the clock are checked [s].
        clock: wall clock [s] (for tests).

    Returns:
        Why the hold ended: ``"timeout"`` or ``"server exited"``.
    """
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0.0):
        raise ValueError(f"timeout must be a positive number of seconds or None, got {timeout}")
    stdin = sys.stdin if stdin is None else stdin
    try:
        fd = stdin.fileno() if stdin.isatty() else None
    except (AttributeError, OSError, ValueError):
        fd = None
    deadline = None if timeout is None else clock() + timeout
    with _sigterm_as_exit():
        while True:
            if view.server is not None and not view.server.running:
                return "server exited"
            wait = poll if deadline is None else min(poll, deadline - clock())
            if wait <= 0.0:
                return "timeout"
            if fd is None:
                time.sleep(wait)
                continue
            ready, _, _ = select.select([fd], [], [], wait)
            if ready:
                if not stdin.readline():  # end of input: stop reading it
                    fd = None
                    continue
                replay()
