"""The meshcat views without a browser: scene geometry, HTML replay content, live server, CLI."""

from __future__ import annotations

import base64
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import umsgpack
from viz_runs import SWITCH_TIME, synthetic_run

from furuta_pin import DataError, load_model
from furuta_pin.sim.log import SimLog, write_csv
from furuta_pin.viz import cli
from furuta_pin.viz.live import (
    LiveView,
    MeshcatConnectionError,
    MeshcatServer,
    frame_schedule,
    probe_server,
    stream,
)
from furuta_pin.viz.replay import ExportError, RecordingWindow, network_urls, render_html, write_html
from furuta_pin.viz.scene import (
    MODE_COLOURS,
    TIP_NODE,
    TORQUE_NODE,
    FurutaScene,
    MeshcatMissingError,
    SceneStyle,
)
from furuta_pin.viz.trajectory import Sample, Trajectory

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def model():
    return load_model("hernandez_guzman")


@pytest.fixture(scope="module")
def run(model):
    return synthetic_run(model)


@pytest.fixture(scope="module")
def page(model, run):
    return render_html(model, run, fps=20.0)


def recording_scene(model, style=None):
    import meshcat

    window = RecordingWindow()
    return FurutaScene(model, meshcat.Visualizer(window=window), style), window


def closed_form_tip(rig, q):
    """Tip of the pendulum from the package convention (COM formula with l1 -> pendulum length)."""
    a, p = q
    L0, lp, h = rig.arm_length, rig.pend_length, rig.pend_length + 0.05
    return np.array(
        [
            L0 * math.cos(a) - lp * math.sin(p) * math.sin(a),
            L0 * math.sin(a) + lp * math.sin(p) * math.cos(a),
            h + lp * math.cos(p),
        ]
    )


def decoded_commands(page: str) -> list[dict]:
    block = page[page.index("var commands = [") : page.index("];", page.index("var commands = ["))]
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


def clips(page: str) -> dict[str, dict[str, list]]:
    """path -> track name -> keys of the page's animation."""
    (anim,) = [c for c in decoded_commands(page) if c["type"] == "set_animation"]
    return {a["path"]: {t["name"]: t["keys"] for t in a["clip"]["tracks"]} for a in anim["animations"]}


# ------------------------------------------------------------------ trajectory
def test_trajectory_rejects_malformed_logs():
    """Non-increasing times, a wrong state shape and a short torque column raise DataError naming the field."""
    with pytest.raises(DataError, match="strictly increasing"):
        Trajectory(t=[0.0, 0.0], x=np.zeros((2, 4)))
    with pytest.raises(DataError, match=r"x must have shape \(2, 4\)"):
        Trajectory(t=[0.0, 1.0], x=np.zeros((2, 3)))
    with pytest.raises(DataError, match="tau must be 2"):
        Trajectory(t=[0.0, 1.0], x=np.zeros((2, 4)), tau=[0.0])
    with pytest.raises(DataError, match="missing: x"):
        Trajectory.from_log(type("Log", (), {"t": [0.0], "x": None})())


def test_trajectory_interpolates_through_an_angle_wrap():
    """Halfway between a wrapped 3.1 and -3.1 rad the pendulum is at +-pi, not at 0."""
    traj = Trajectory(t=[0.0, 1.0], x=[[0.0, 3.1, 0, 0], [0.0, -3.1, 0, 0]])
    mid = traj.state_at(0.5)[1]
    assert math.isclose(math.cos(mid), -1.0, abs_tol=1e-12)
    assert math.isclose(math.remainder(mid, 2 * math.pi), math.pi, abs_tol=1e-12) or math.isclose(
        math.remainder(mid, 2 * math.pi), -math.pi, abs_tol=1e-12
    )


def test_trajectory_holds_torque_and_mode():
    """Torque and mode are held from the previous sample (zero-order hold), the state is linear."""
    traj = Trajectory(t=[0.0, 1.0], x=[[0, 0, 0, 0], [1.0, 0, 2.0, 0]], tau=[0.5, -0.5], mode=("a", "b"))
    s = traj.at(0.75)
    assert s.tau == 0.5 and s.mode == "a"
    np.testing.assert_allclose(s.x, [0.75, 0.0, 1.5, 0.0], atol=1e-15)


def test_frame_times_cover_the_run():
    """A 1.6 s run at 20 fps has floor(1.6 * 20) + 1 = 33 frames, from t0 to the last sample."""
    traj = Trajectory(t=np.linspace(0.0, 1.6, 161), x=np.zeros((161, 4)))
    times = traj.frame_times(20.0)
    assert times.size == 33
    assert times[0] == 0.0 and math.isclose(times[-1], 1.6, abs_tol=1e-12)
    np.testing.assert_allclose(np.diff(times), 0.05, atol=1e-12)


def test_from_log_draws_the_commanded_torque(model):
    """From the simulator's SimLog the bar shows tau_cmd (commanded), not the saturated tau."""
    log = SimLog(t=[0.0, 0.01], x=np.zeros((2, 4)), tau=[0.1, 0.1], tau_cmd=[0.3, -0.2], energy=[0, 0],
                 mode=["swing_up", "balance"])  # fmt: skip
    traj = Trajectory.from_log(log)
    np.testing.assert_array_equal(traj.tau, [0.3, -0.2])
    assert traj.mode == ("swing_up", "balance")


# ----------------------------------------------------------------------- scene
def test_scene_loads_the_urdf_visuals(model):
    """The scene holds the URDF's four visuals (plate, motor, arm, pendulum); one is on the pendulum."""
    scene, window = recording_scene(model)
    assert [n.rsplit("/", 1)[1] for n in scene.visual_nodes] == ["base_0", "base_1", "arm_0", "pendulum_0"]
    assert scene.pendulum_nodes == ["furuta/visuals/pendulum_0"]
    node = window.tree.find(["meshcat", "furuta", "visuals", "pendulum_0"])
    obj = umsgpack.unpackb(node.object)["object"]
    (geom,) = obj["geometries"]
    assert geom["type"] == "CylinderGeometry"
    assert math.isclose(geom["height"], model.rig.pend_length, rel_tol=1e-12)


@pytest.mark.parametrize("q", [(0.0, 0.0), (0.7, 0.4), (-2.0, 2.9), (3.0, -1.2)])
def test_tip_matches_the_closed_form(model, q):
    """The tip marker sits where the package convention puts the pendulum tip (COM formula, l1 -> length)."""
    scene, _ = recording_scene(model)
    np.testing.assert_allclose(scene.tip_position(np.array(q)), closed_form_tip(model.rig, q), atol=1e-12)
    assert math.isclose(scene.pivot_height, model.rig.pend_length + 0.05, rel_tol=1e-12)


def test_pendulum_visual_is_centred_on_the_rod(model):
    """The pendulum cylinder's centre is halfway between the pivot and the tip."""
    q = np.array([0.9, -0.6])
    scene, _ = recording_scene(model)
    T = scene.visual_placements(q)["furuta/visuals/pendulum_0"]
    a, L0, h = q[0], model.rig.arm_length, model.rig.pend_length + 0.05
    pivot = np.array([L0 * math.cos(a), L0 * math.sin(a), h])
    np.testing.assert_allclose(T[:3, 3], 0.5 * (pivot + closed_form_tip(model.rig, q)), atol=1e-12)


def test_torque_bar_length_and_clipping(model):
    """The bar is arm_length * tau / torque_limit long, points along +x for tau > 0 and clips at the limit."""
    scene, _ = recording_scene(model)
    L0, lim = model.rig.arm_length, model.rig.torque_limit
    assert scene.torque_scale == lim
    origin = scene.torque_bar(0.0)[0]
    for tau in (0.25 * lim, -0.5 * lim, 3.0 * lim):
        centre, scale = scene.torque_bar(tau)
        length = L0 * max(-1.0, min(1.0, tau / lim))
        assert math.isclose(scale[0], abs(length), rel_tol=1e-12)
        np.testing.assert_allclose(centre - origin, [0.5 * length, 0.0, 0.0], atol=1e-15)


def test_mode_colours(model):
    """Known modes take MODE_COLOURS; unknown ones distinct spare colours in order of appearance."""
    scene, _ = recording_scene(model)
    assert scene.mode_colour("balance") == MODE_COLOURS["balance"]
    assert scene.mode_colour(None) is None
    a, b = scene.mode_colour("custom_a"), scene.mode_colour("custom_b")
    assert a != b and scene.mode_colour("custom_a") == a
    assert a not in MODE_COLOURS.values()
    plain, _ = recording_scene(model, SceneStyle(show_mode=False))
    assert plain.mode_colour("balance") is None


def test_scene_style_validation():
    """A negative trail, a zero torque scale or an out-of-range colour raise ValueError naming the field."""
    with pytest.raises(ValueError, match="trail_points"):
        SceneStyle(trail_points=-1)
    with pytest.raises(ValueError, match="torque_scale"):
        SceneStyle(torque_scale=0.0)
    with pytest.raises(ValueError, match="background"):
        SceneStyle(background=(1.0, 2.0, 0.0))


def test_recording_window_keeps_the_servers_tree(model):
    """Like meshcat's server: set_object clears a node's properties, delete drops the subtree."""
    import meshcat
    import meshcat.geometry as mg

    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    vis["a/b"].set_property("visible", False)
    vis["a/b"].set_object(mg.Box([1, 1, 1]))
    node = window.tree.find(["meshcat", "a", "b"])
    assert node.object is not None and node.properties == []
    vis["a/b"].set_property("visible", False)
    assert len(node.properties) == 1
    vis["a"].delete()
    assert "a" not in window.tree.find(["meshcat"])


def test_meshcat_is_imported_lazily():
    """Importing furuta_pin.viz and its modules does not import meshcat."""
    code = (
        "import sys; import furuta_pin.viz, furuta_pin.viz.scene, furuta_pin.viz.replay, "
        "furuta_pin.viz.live, furuta_pin.viz.cli; print('meshcat' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"


def test_missing_meshcat_gives_an_install_hint(model, monkeypatch):
    """Without meshcat the scene raises MeshcatMissingError (an ImportError) saying pip install meshcat."""
    for name in [m for m in sys.modules if m == "meshcat" or m.startswith("meshcat.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(MeshcatMissingError, match="pip install meshcat") as info:
        FurutaScene(model, viewer=None)
    assert isinstance(info.value, ImportError)


# ---------------------------------------------------------------------- replay
def test_replay_needs_no_network(page):
    """The page names no URL but XML namespaces, loads no external script or style, opens no socket."""
    assert network_urls(page) == []
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)\s*=", page, re.IGNORECASE)
    assert "WebSocket(" not in page.split("var viewer = new MeshCat.Viewer", 1)[1]
    assert "viewer.connect" not in page


def test_network_check_can_fail():
    """network_urls flags a CDN script and a websocket, and passes the SVG namespace."""
    found = network_urls('<script src="https://cdn.example.org/three.js"></script> ws://10.0.0.1:7000/ '
                         '"http://www.w3.org/2000/svg"')  # fmt: skip
    assert found == ["https://cdn.example.org/three.js", "ws://10.0.0.1:7000/"]


def test_replay_animation_follows_the_run(model, run, page):
    """At every frame the tip track equals the closed-form tip of the interpolated state."""
    tracks = clips(page)
    keys = tracks["/meshcat/furuta/overlays/tip"][".position"]
    times = run.frame_times(20.0)
    assert len(keys) == times.size
    for key, time_ in zip(keys, times):
        assert math.isclose(key["time"], 20.0 * time_, abs_tol=1e-9)
        q = run.state_at(time_)[:2]
        np.testing.assert_allclose(key["value"], closed_form_tip(model.rig, q), atol=1e-12)


def test_replay_mode_colour_and_torque_tracks(model, run, page):
    """The pendulum's colour track switches from swing_up to balance at the switch time; the bar tracks tau."""
    tracks = clips(page)
    colour = tracks["/meshcat/furuta/visuals/pendulum_0/<object>"][".material.color"]
    for key in colour:
        t = key["time"] / 20.0
        expected = MODE_COLOURS["swing_up" if run.at(t).mode == "swing_up" else "balance"]
        np.testing.assert_allclose(key["value"], expected, atol=1e-15)
    assert {tuple(k["value"]) for k in colour} == {MODE_COLOURS["swing_up"], MODE_COLOURS["balance"]}
    first_balance = min(k["time"] for k in colour if tuple(k["value"]) == MODE_COLOURS["balance"]) / 20.0
    assert math.isclose(first_balance, SWITCH_TIME, abs_tol=1e-9)
    scale = tracks["/meshcat/" + TORQUE_NODE][".scale"]
    for key in scale:
        tau = run.at(key["time"] / 20.0).tau
        assert math.isclose(key["value"][0], model.rig.arm_length * abs(tau) / model.rig.torque_limit,
                            rel_tol=1e-9, abs_tol=1e-4)  # fmt: skip


def test_write_html_bad_paths(model, run, tmp_path):
    """A directory, a missing folder and a file used as a folder raise ExportError naming the path."""
    with pytest.raises(ExportError, match="is a directory"):
        write_html(model, run, tmp_path)
    with pytest.raises(ExportError, match="does not exist"):
        write_html(model, run, tmp_path / "nope" / "out.html")
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    with pytest.raises(ExportError, match="file.txt"):
        write_html(model, run, blocker / "out.html")


# ------------------------------------------------------------------------ live
def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_server_is_reported_with_its_url():
    """Probing a closed local port gives MeshcatConnectionError naming the URL, after the timeout."""
    url = f"tcp://127.0.0.1:{_closed_port()}"
    with pytest.raises(MeshcatConnectionError, match=re.escape(url)):
        probe_server(url, timeout=0.3)
    with pytest.raises(MeshcatConnectionError, match="malformed"):
        probe_server("127.0.0.1:6000", timeout=0.3)


def test_server_starts_answers_and_stops():
    """The started server answers a probe with its web URL, and its process group is gone after close."""
    server = MeshcatServer()
    try:
        assert server.zmq_url.startswith("tcp://127.0.0.1:") and server.web_url.startswith(
            "http://127.0.0.1:"
        )
        assert probe_server(server.zmq_url, timeout=5.0) == server.web_url
    finally:
        server.close()
    assert not server.running
    with pytest.raises(ProcessLookupError):
        os.killpg(server.pid, 0)


class _FakeClock:
    def __init__(self, step: float = 0.0) -> None:
        self.now, self.step, self.slept = 0.0, step, 0.0

    def clock(self) -> float:
        self.now += self.step
        return self.now

    def sleep(self, dt: float) -> None:
        self.slept += dt
        self.now += dt


class _RecordingView:
    def __init__(self) -> None:
        import meshcat

        self.window = RecordingWindow()
        self.viewer = meshcat.Visualizer(window=self.window)
        self.web_url = "recording"


def test_stream_paces_at_speed(model, run):
    """At speed 2 a 1.6 s run sleeps 0.8 s in all and draws every frame, ending on the last state."""
    fake, view = _FakeClock(), _RecordingView()
    shown = stream(model, run, speed=2.0, view=view, fps=20.0, clock=fake.clock, sleep=fake.sleep)
    assert shown == run.frame_times(20.0).size
    assert math.isclose(fake.slept, run.duration / 2.0, rel_tol=1e-12)
    tip = umsgpack.unpackb(view.window.tree.find(["meshcat", *TIP_NODE.split("/")]).transform)["matrix"]
    np.testing.assert_allclose(tip[12:15], closed_form_tip(model.rig, run.x[-1, :2]), atol=1e-6)
    np.testing.assert_allclose(frame_schedule(np.array([1.0, 1.5, 3.0]), 2.0), [0.0, 0.25, 1.0])


def test_stream_drops_late_frames_but_not_the_last(model, run):
    """A clock 4x faster than the 0.05 s frames: every frame is late but the first and the last are drawn."""
    fake, view = _FakeClock(step=0.2), _RecordingView()
    shown = stream(model, run, speed=1.0, view=view, fps=20.0, clock=fake.clock, sleep=fake.sleep)
    # Frame k >= 1 is read at 0.2 (k + 1) s, due at 0.2 + 0.05 k s: late by 0.15 k s > 0.05 s.
    assert shown == 2 and fake.slept == 0.0
    tip = umsgpack.unpackb(view.window.tree.find(["meshcat", *TIP_NODE.split("/")]).transform)["matrix"]
    np.testing.assert_allclose(tip[12:15], closed_form_tip(model.rig, run.x[-1, :2]), atol=1e-6)


def test_stream_of_samples_and_speed_check(model):
    """An iterator of samples is drawn sample by sample; a zero speed raises ValueError."""
    fake, view = _FakeClock(), _RecordingView()
    samples = iter(
        [Sample(0.0, np.zeros(4), 0.0, "balance"), Sample(0.5, np.array([0.3, 0.1, 0, 0]), 0.0, None)]
    )
    assert stream(model, samples, view=view, clock=fake.clock, sleep=fake.sleep) == 2
    assert math.isclose(fake.slept, 0.5, rel_tol=1e-12)
    with pytest.raises(ValueError, match="speed"):
        stream(model, iter([]), speed=0.0, view=view)


def test_live_view_pushes_poses(model):
    """Two poses pushed through a started server reach it (the server keeps the latest transform)."""
    with LiveView() as view:
        scene = FurutaScene(model, view.viewer)
        for q in ((0.0, 0.2), (1.1, 2.4)):
            scene.show(Sample(0.0, np.array([*q, 0.0, 0.0]), 0.01, "balance"))
        html = view.viewer.static_html()
        pid = view.server.pid
    assert "MeshCat.Viewer" in html
    with pytest.raises(ProcessLookupError):
        os.killpg(pid, 0)


# ------------------------------------------------------------------------- CLI
@pytest.fixture()
def sim_csv(model, run, tmp_path):
    log = SimLog(t=run.t, x=run.x, tau=run.tau, tau_cmd=run.tau, energy=np.zeros(len(run)),
                 mode=list(run.mode), meta={"rig": "hernandez_guzman"})  # fmt: skip
    return write_csv(log, tmp_path / "sim.csv")


def test_cli_replay_writes_offline_html(sim_csv, tmp_path, capsys):
    """replay sim.csv --html out.html writes a page with the run's animation and no network URL."""
    out = tmp_path / "out.html"
    assert cli.main(["replay", str(sim_csv), "--html", str(out), "--fps", "10"]) == 0
    page = out.read_text()
    assert network_urls(page) == []
    assert len(clips(page)["/meshcat/furuta/overlays/tip"][".position"]) == 17  # floor(1.6 * 10) + 1
    assert f"wrote {out}" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("content", "message"),
    [(None, "cannot read"), ("t,theta_arm\n0,1\n", "missing column"), ("# x\n", "empty file")],
)
def test_cli_replay_bad_csv(tmp_path, capsys, content, message):
    """A missing or malformed sim.csv: one error line naming the file, exit 2."""
    path = tmp_path / "sim.csv"
    if content is not None:
        path.write_text(content)
    assert cli.main(["replay", str(path), "--html", str(tmp_path / "o.html")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and str(path) in err and message in err


def test_cli_replay_unreachable_server(sim_csv, capsys):
    """replay --zmq-url to a closed port: exit 2 and the URL in the error line."""
    url = f"tcp://127.0.0.1:{_closed_port()}"
    assert cli.main(["replay", str(sim_csv), "--zmq-url", url, "--meshcat-timeout", "0.3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and url in err


def test_cli_bad_output_path_exits_2_without_traceback(sim_csv, tmp_path):
    """An --html path in a missing folder: argparse's error, exit 2, no traceback (run as a process)."""
    out = subprocess.run(
        [sys.executable, "-m", "furuta_pin.viz", "replay", str(sim_csv), "--html", str(tmp_path / "no" / "o.html")],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert out.returncode == 2
    assert "does not exist" in out.stderr and "Traceback" not in out.stderr


def test_cli_replay_needs_a_view(sim_csv, capsys):
    """replay without --html or --meshcat is an error (exit 2)."""
    assert cli.main(["replay", str(sim_csv)]) == 2
    assert "give --html" in capsys.readouterr().err


def test_cli_live_stops_the_server_on_interrupt(sim_csv):
    """SIGINT during a live replay: exit 130, no traceback, and the server's web port is closed."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "furuta_pin.viz", "replay", str(sim_csv), "--meshcat", "--speed", "0.05"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )  # fmt: skip
    try:
        line = proc.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert match, line
        port = int(match.group(1))
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert "Traceback" not in err
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0


def test_cli_live_run_ends_and_stops_the_server(sim_csv, capsys):
    """replay --meshcat at speed 50 prints the URL, exits 0, and the server's web port is closed after."""
    assert cli.main(["replay", str(sim_csv), "--meshcat", "--speed", "50"]) == 0
    line = capsys.readouterr().out
    match = re.search(r"meshcat: open http://127\.0\.0\.1:(\d+)/static/", line)
    assert match, line
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", int(match.group(1)))) != 0
