"""The served Meshcat viewer: only with --view, on 127.0.0.1 by default, one URL message, and
a server process that ends with its parent (close, SIGINT, SIGTERM, SIGKILL)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import viewer
from cdpr_pin.app.cli import main

PROC = Path("/proc")
needs_proc = pytest.mark.skipif(not (PROC / "net" / "tcp").is_file(), reason="needs Linux /proc")
URL_MESSAGE = "You can open the visualizer by visiting the following URL:"


def listeners(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    out = set()
    for table in ("tcp", "tcp6"):
        path = PROC / "net" / table
        if not path.is_file():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].rsplit(":", 1)
            if int(hex_port, 16) == port and fields[3] == "0A":  # LISTEN
                out.add(address)
    return out


def port_of(url: str) -> int:
    return int(url.split(":")[2].split("/")[0])


def alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, or a pid that is gone, has ended)."""
    status = PROC / str(pid) / "status"
    try:
        state = next(x for x in status.read_text().splitlines() if x.startswith("State:"))
    except (FileNotFoundError, ProcessLookupError):
        return False
    return "Z" not in state.split()[1]


def children(pid: int) -> list[int]:
    out = []
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            try:
                text = (entry / "status").read_text()
            except OSError:
                continue
            ppid = next(x for x in text.splitlines() if x.startswith("PPid:")).split()[1]
            if int(ppid) == pid:
                out.append(int(entry.name))
    return out


def refused(url: str) -> bool:
    try:
        urllib.request.urlopen(url, timeout=2).close()
    except (urllib.error.URLError, ConnectionError, OSError):
        return True
    return False


def wait_until(condition, timeout=15.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def fetch(url: str) -> str:
    with urllib.request.urlopen(url, timeout=10) as response:
        assert response.status == 200
        return response.read().decode("utf-8")


@needs_proc
def test_viewer_serves_the_scene_and_its_overlay_on_localhost_only(capsys):
    robot = cdpr_pin.thesis_robot()
    with viewer.Viewer() as session:
        url = session.url
        assert url.startswith("http://127.0.0.1:")
        assert listeners(port_of(url)) == {"0100007F"}  # 127.0.0.1, no IPv6, no 0.0.0.0
        pts = np.array([[0.0, 0.0, -1.0], [0.2, 0.1, -0.8]])
        viewer.draw(robot, robot.home_pose, pts, pts[:, 2], "$z$ [m]", target=session)
        page = fetch(url)
        assert "<html" in page.lower() and 'id="cdpr-overlay"' in page
        assert "main.min.js" in page
        assert 'id="cdpr-overlay"' in session.static_html()
        process = session.server_process
    assert process.poll() is not None
    assert refused(url)
    assert capsys.readouterr().err.count(URL_MESSAGE) == 1


@needs_proc
def test_host_option_binds_every_interface():
    with viewer.Viewer(host="0.0.0.0", announce=False) as session:
        assert listeners(port_of(session.url)) == {"00000000"}


def test_served_scene_equals_the_exported_scene():
    robot = cdpr_pin.thesis_robot()
    recorder = viewer.draw(robot, robot.home_pose)
    with viewer.Viewer(announce=False) as session:
        session.display(recorder)
        assert session.static_html() == recorder.html()
        assert 'id="cdpr-overlay"' in fetch(session.url)


def test_serve_returns_after_the_time_limit_and_ends_the_server(capsys):
    robot = cdpr_pin.thesis_robot()
    url = viewer.serve(viewer.draw(robot, robot.home_pose), seconds=0.2)
    assert url.startswith("http://127.0.0.1:") and refused(url)
    assert capsys.readouterr().err.count(URL_MESSAGE) == 1


def test_show_draws_into_one_new_viewer_on_the_given_host():
    robot = cdpr_pin.thesis_robot()
    with viewer.show(robot, robot.home_pose, host="127.0.0.1") as session:
        assert session.url.startswith("http://127.0.0.1:")
        again = viewer.show(robot, robot.home_pose, viewer=session)
        assert again is session and 'id="cdpr-overlay"' in fetch(session.url)


SESSION_SCRIPT = """
import sys, time
from cdpr_pin import viewer
v = viewer.Viewer(announce=False)
print(v.url, v.server_process.pid, flush=True)
time.sleep(120)
"""


@needs_proc
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_server_ends_with_its_parent(signum):
    parent = subprocess.Popen(
        [sys.executable, "-c", SESSION_SCRIPT], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        url, pid = parent.stdout.readline().decode().split()
        pid = int(pid)
        assert pid in children(parent.pid) and alive(pid)
        assert not refused(url)
        parent.send_signal(signum)
        parent.wait(timeout=30)
        assert wait_until(lambda: not alive(pid)), "the server outlived its parent"
        assert wait_until(lambda: refused(url)), "the port is still open"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        parent.stdout.close()
        parent.stderr.close()


def test_plain_sensitivity_run_starts_no_server(tmp_path, monkeypatch, capsys):
    def no_server(*args, **kwargs):
        raise AssertionError("a Meshcat server was started without --view")

    monkeypatch.setattr("cdpr_pin.viewer.session.start_server", no_server)
    argv = ["sensitivity", "--grid", "3x3x3x1", "--out", str(tmp_path), "--no-figures"]
    assert main(argv) == 0
    assert (tmp_path / "scene.html").is_file()
    captured = capsys.readouterr()
    assert URL_MESSAGE not in captured.out + captured.err


CLI = "from cdpr_pin.app.cli import main; raise SystemExit(main())"


@needs_proc
def test_sensitivity_view_prints_one_url_and_its_server_ends_on_sigterm(tmp_path):
    argv = ["sensitivity", "--grid", "3x3x3x1", "--out", str(tmp_path), "--no-figures", "--view"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cli = subprocess.Popen(
        [sys.executable, "-c", CLI, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        text=True,
    )
    try:
        lines = []
        while not any("http://" in line for line in lines):
            line = cli.stderr.readline()
            assert line, f"the CLI ended before serving: {''.join(lines)}"
            lines.append(line)
        url = next(line.strip() for line in lines if line.startswith("http://"))
        assert url.startswith("http://127.0.0.1:")
        servers = children(cli.pid)
        assert len(servers) == 1 and not refused(url)
        cli.send_signal(signal.SIGTERM)
        cli.wait(timeout=30)
        err = "".join(lines) + cli.stderr.read()
        out = cli.stdout.read()
        assert (out + err).count(URL_MESSAGE) == 1
        assert wait_until(lambda: not alive(servers[0])), "the server outlived the CLI"
        assert wait_until(lambda: refused(url))
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait()
        cli.stdout.close()
        cli.stderr.close()
