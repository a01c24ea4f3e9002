"""The replay server's edges: loopback by default, two at once, ports in use, paths outside its
files, folders that are not brews; and the command line around it."""

from __future__ import annotations

import http.client
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lattebot.errors import InputError
from lattebot.view.command import start


@pytest.fixture(scope="module")
def brew_dir(default_brew):  # type: ignore[no-untyped-def]
    return default_brew[1]


@pytest.fixture(scope="module")
def viewer(brew_dir):  # type: ignore[no-untyped-def]
    v = start(brew_dir, port=0)
    yield v
    v.stop()


def _get(port: int, path: str, host: str = "127.0.0.1") -> tuple[int, bytes]:
    c = http.client.HTTPConnection(host, port, timeout=10)
    c.putrequest("GET", path, skip_accept_encoding=True)  # the path goes out exactly as written
    c.endheaders()
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, body


def _listening_addresses(port: int) -> set[str]:
    """Local addresses of the sockets listening on ``port`` (Linux /proc/net/tcp*)."""
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":  # LISTEN
                out.add(addr)
    return out


def test_it_serves_its_page_on_loopback_only_by_default(viewer):
    assert viewer.host == "127.0.0.1" and viewer.url == f"http://127.0.0.1:{viewer.port}/"
    status, body = _get(viewer.port, "/")
    assert status == 200 and b"<html" in body.lower()
    if sys.platform.startswith("linux"):
        assert _listening_addresses(viewer.port) == {"0100007F"}  # 127.0.0.1, nothing else


def test_paths_outside_the_pages_own_files_are_refused(viewer, brew_dir):
    secret = brew_dir.parent / "viewer_secret.txt"
    secret.write_text("do not serve me")
    for path in ("/../viewer_secret.txt", "/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2fetc%2fpasswd",
                 "/..\\..\\etc\\passwd", f"/{secret}", "/etc/passwd", "/report.json", "/trajectory.csv",
                 "/recording.npz", f"/..{brew_dir}/report.json"):
        status, body = _get(viewer.port, path)
        assert status == 404, path
        assert b"do not serve me" not in body and b"root:" not in body and b"cycle_time_s" not in body


def test_two_viewers_run_at_once(viewer, brew_dir):
    other = start(brew_dir, port=0)
    try:
        assert other.port != viewer.port
        assert _get(other.port, "/")[0] == 200 and _get(viewer.port, "/")[0] == 200
    finally:
        other.stop()
    assert _get(viewer.port, "/")[0] == 200  # stopping one leaves the other serving


def test_a_port_in_use_is_a_clear_error(brew_dir):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(InputError, match=rf"port {port} on 127.0.0.1 is in use.*--port"):
            start(brew_dir, port=port)


def test_a_bad_port_or_host_is_a_clear_error(brew_dir):
    with pytest.raises(InputError, match="--port must be"):
        start(brew_dir, port=70000)
    with pytest.raises(InputError, match="cannot serve on 192.0.2.1"):
        start(brew_dir, host="192.0.2.1", port=8765)  # TEST-NET: not an address of this machine


def _cli(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lattebot.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_the_command_line_refuses_what_is_not_a_brew(tmp_path):
    r = _cli("view", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "is not a brew folder" in r.stderr and "lattebot brew --out" in r.stderr
    r = _cli("view", str(tmp_path / "nowhere"))
    assert r.returncode == 2 and "is not a folder" in r.stderr


def test_the_command_line_prints_the_address_and_serves_until_stopped(brew_dir, tmp_path):
    # A folder without its recording: the page still opens, and the terminal says what to rerun.
    for name in ("report.json", "trajectory.csv"):
        shutil.copy(brew_dir / name, tmp_path / name)
    p = subprocess.Popen([sys.executable, "-m", "lattebot.cli", "view", str(tmp_path), "--port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line, t0 = "", time.monotonic()
        while "replay of" not in line and time.monotonic() - t0 < 60:
            line = p.stdout.readline()  # type: ignore[union-attr]
            assert line or p.poll() is None, p.stderr.read()  # type: ignore[union-attr]
        m = re.search(r"at http://127\.0\.0\.1:(\d+)/", line)
        assert m, line
        assert _get(int(m.group(1)), "/")[0] == 200
    finally:
        p.terminate()
        _, err = p.communicate(timeout=20)
    assert "no recording.npz" in err and f"lattebot brew --out {tmp_path}" in err
