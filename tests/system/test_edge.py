"""The HTTP edge of a live ``shimmy serve`` on loopback: slow clients (slowloris) do not keep
connections, uvicorn's concurrency limit holds, and the bind policy and the access mode of the
start-up log. Every socket here connects to 127.0.0.1 only."""

from __future__ import annotations

import json
import socket
import time

import httpx
import pytest

from app.service.http_server import is_loopback
from tests.support.server import LiveServer, free_port

TIMEOUT_S = 1.0


def dribbler(port: int, first: bytes = b"GET /healthz HTTP/1.1\r\nHost: x\r\n") -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    s.setblocking(False)
    if first:
        s.sendall(first)
    return s


def read_until_closed(s: socket.socket) -> bytes:
    s.setblocking(True)
    s.settimeout(5)
    out = b""
    while True:
        try:
            chunk = s.recv(4096)
        except (ConnectionResetError, TimeoutError):
            break
        if not chunk:
            break
        out += chunk
    s.close()
    return out


def closed(s: socket.socket) -> bool:
    """Whether the server closed ``s`` (a non-blocking peek)."""
    try:
        data = s.recv(4096, socket.MSG_PEEK)
    except BlockingIOError:
        return False
    except ConnectionResetError:
        return True
    return data == b"" or data.startswith(b"HTTP/1.1 408")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    env = {"SHIMMY_HEADER_TIMEOUT_S": str(TIMEOUT_S), "SHIMMY_LIMIT_CONCURRENCY": "3"}
    with LiveServer(tmp_path_factory.mktemp("edge"), env=env) as srv:
        yield srv


def test_slow_clients_are_cut_off_and_the_connection_limit_holds(server):
    t0 = time.monotonic()
    slow = [dribbler(server.port) for _ in range(2)]
    silent = dribbler(server.port, first=b"")  # connects and sends nothing at all
    # three connections held: the limit (3) answers 503 at once instead of queueing
    r = httpx.get(server.url + "/healthz", timeout=5)
    assert r.status_code == 503, r.text
    lasted = {}
    while len(lasted) < 3 and time.monotonic() - t0 < 10:
        for k, s in enumerate([*slow, silent]):
            if k in lasted:
                continue
            if closed(s):
                lasted[k] = time.monotonic() - t0
            elif k < 2:
                try:
                    s.sendall(b"X")  # one header byte every 0.1 s
                except OSError:
                    lasted[k] = time.monotonic() - t0
        time.sleep(0.1)
    assert sorted(lasted) == [0, 1, 2], lasted
    assert all(TIMEOUT_S - 0.2 <= t <= TIMEOUT_S + 1.5 for t in lasted.values()), lasted
    answers = [read_until_closed(s) for s in slow]
    assert all(a.startswith(b"HTTP/1.1 408 Request Timeout") for a in answers), answers
    # the slots are free again
    assert httpx.get(server.url + "/healthz", timeout=5).status_code == 200
    print(f"slowloris: connections closed after {sorted(round(t, 2) for t in lasted.values())} s")


def test_a_keep_alive_connection_that_dribbles_its_next_request_is_cut_off(server):
    s = socket.create_connection(("127.0.0.1", server.port), timeout=5)
    s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    length = int(
        next(ln for ln in head.split(b"\r\n") if ln.lower().startswith(b"content-length")).split(
            b":"
        )[1]
    )
    body = b""
    while len(body) < length:
        body += s.recv(length - len(body))
    assert head.startswith(b"HTTP/1.1 200") and json.loads(body)["status"] == "ok"
    t0 = time.monotonic()
    s.sendall(b"GET /heal")  # the next request, never finished
    rest = read_until_closed(s)
    assert rest.startswith(b"HTTP/1.1 408") and time.monotonic() - t0 < TIMEOUT_S + 1.5


def test_a_request_that_arrives_in_time_is_served_and_a_dribbled_body_is_not(server):
    body = json.dumps({"model": "dual_axle_9dof", "speeds_kmh": [40.0], "excitations_deg": [2.0]})
    head = (
        "POST /v1/sweeps HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n"
    ).encode()
    s = socket.create_connection(("127.0.0.1", server.port), timeout=120)
    s.sendall(head[:20])
    time.sleep(0.3)
    s.sendall(head[20:])
    time.sleep(0.3)
    s.sendall(body.encode())  # all within the limit: served, however long it then computes
    answer = read_until_closed(s)
    assert answer.startswith(b"HTTP/1.1 200"), answer[:300]
    s = socket.create_connection(("127.0.0.1", server.port), timeout=5)
    s.sendall(head + body[:5].encode())
    t0 = time.monotonic()
    answer = read_until_closed(s)  # the rest of the body never comes
    assert answer.startswith(b"HTTP/1.1 408") and time.monotonic() - t0 < TIMEOUT_S + 1.5


def test_start_up_log_says_the_access_mode(tmp_path):
    srv = LiveServer(tmp_path / "mode")
    with srv:
        assert "access: single-user mode, no API keys" in srv.log()
    key = srv.add_user("alice")
    with srv:
        assert "access: API keys required (1 active users)" in srv.log()
        r = httpx.get(srv.url + "/v1/jobs", timeout=10)
        assert r.status_code == 401 and r.headers["www-authenticate"].startswith("Bearer")
        r = httpx.get(srv.url + "/v1/jobs", headers={"Authorization": f"Bearer {key}"}, timeout=10)
        assert r.status_code == 200


def test_a_non_loopback_bind_without_users_refuses_to_start(tmp_path):
    srv = LiveServer(tmp_path / "bind")
    port = free_port()
    t0 = time.monotonic()
    out = srv.shimmy("serve", "--host", "0.0.0.0", "--port", str(port), timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "refusing to serve 0.0.0.0 without users" in out.stderr
    assert "--allow-unauthenticated" in out.stderr and "shimmy users add" in out.stderr
    assert time.monotonic() - t0 < 120


@pytest.mark.parametrize(
    "host, loopback",
    [
        ("127.0.0.1", True),
        ("127.3.2.1", True),
        ("::1", True),
        ("[::1]", True),
        ("localhost", True),
        ("0.0.0.0", False),
        ("::", False),
        ("", False),
        ("10.1.2.3", False),
        ("192.168.0.10", False),
        ("2001:db8::1", False),
    ],
)
def test_what_counts_as_loopback(host, loopback):
    assert is_loopback(host) is loopback
