"""Keys and ownership in-process (TestClient, fake job kinds): another user's job answers 404 on
every job route, admins see all, 401 + WWW-Authenticate for no, wrong and revoked keys, keys
stored hashed, single-user and locked modes, the 429 limits, CORS, the OpenAPI security
scheme, and the ``shimmy users`` commands."""

from __future__ import annotations

import sqlite3
import time
import uuid

import pytest

from app.cli import main as shimmy
from app.service.users import Users, split_key, verify_secret
from tests.support.jobs import failing_job, slow_job
from tests.support.polling import wait_state
from tests.support.service import client, fake_kind, fake_recommendation, registry

JOB_ROUTES = ("", "/result", "/events", "/report", "/report.pdf")


def kinds():
    return registry(
        fake_recommendation(), fake_kind("slow", slow_job), fake_kind("fail", failing_job)
    )


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def users_of(c) -> Users:
    return Users(c.app.state.service.store.engine)


def submit(c, key: str, kind: str = "slow", **body) -> dict:
    r = c.post(f"/v1/test-{kind}", json=body, headers=bearer(key))
    assert r.status_code == 202, r.text
    return r.json()


def assert_401(r, invalid: bool) -> None:
    assert r.status_code == 401, r.text
    challenge = r.headers["www-authenticate"]
    assert challenge.startswith('Bearer realm="shimmy"'), challenge
    assert ('error="invalid_token"' in challenge) is invalid, challenge
    assert r.json()["detail"]


def test_another_users_job_is_404_on_every_route_and_admins_see_all(tmp_path):
    with client(tmp_path, kinds=kinds()) as c:
        u = users_of(c)
        alice, bob, root = u.add("alice"), u.add("bob"), u.add("root", "admin")
        failed = submit(c, alice, "fail")
        wait_state(c, failed["id"], headers=bearer(alice), timeout=30)
        mine = submit(c, bob, steps=1, dt=0.0)
        wait_state(c, mine["id"], headers=bearer(bob), timeout=30)
        running = submit(c, alice, steps=3000, dt=0.01)  # 30 s: cancelled below
        assert running["owner"] == "alice" and mine["owner"] == "bob"

        unknown = uuid.uuid4().hex
        for job in (running["id"], failed["id"]):
            for tail in JOB_ROUTES:
                r = c.get(f"/v1/jobs/{job}{tail}", headers=bearer(bob))
                nobody = c.get(f"/v1/jobs/{unknown}{tail}", headers=bearer(bob))
                assert r.status_code == nobody.status_code == 404, (tail, r.text)
                # the same answer as for a job that does not exist: nothing is revealed
                assert r.json()["detail"].replace(job, unknown) == nobody.json()["detail"]
        r = c.delete(f"/v1/jobs/{running['id']}", headers=bearer(bob))
        assert r.status_code == 404
        r = c.post(f"/v1/jobs/{failed['id']}/resubmit", headers=bearer(bob))
        assert r.status_code == 404
        page = c.get("/v1/jobs", headers=bearer(bob)).json()
        assert [j["id"] for j in page["items"]] == [mine["id"]] and page["total"] == 1
        assert c.get(f"/v1/jobs/{running['id']}", headers=bearer(alice)).json()["state"] in (
            "queued",
            "running",
        )
        page = c.get("/v1/jobs", headers=bearer(alice)).json()
        assert {j["id"] for j in page["items"]} == {running["id"], failed["id"]}

        # an admin sees, streams, resubmits and cancels anybody's job
        page = c.get("/v1/jobs", headers=bearer(root)).json()
        assert page["total"] == 3 and {j["owner"] for j in page["items"]} == {"alice", "bob"}
        assert c.get(f"/v1/jobs/{failed['id']}", headers=bearer(root)).status_code == 200
        with c.stream("GET", f"/v1/jobs/{failed['id']}/events", headers=bearer(root)) as s:
            assert s.status_code == 200
            events = [x for x in s.iter_lines() if x.startswith("data: ")]
        assert '"state":"failed"' in events[-1]
        r = c.post(f"/v1/jobs/{failed['id']}/resubmit", headers=bearer(root))
        assert r.status_code == 202 and r.json()["owner"] == "alice"  # the job stays alice's
        r = c.delete(f"/v1/jobs/{running['id']}", headers=bearer(root))
        assert r.status_code == 202
        assert wait_state(c, running["id"], headers=bearer(root))["state"] == "cancelled"
        assert wait_state(c, mine["id"], headers=bearer(bob))["state"] == "done"
        r = c.get(f"/v1/jobs/{mine['id']}/result", headers=bearer(bob))
        assert r.status_code == 200 and r.json()["job_id"] == mine["id"]
        assert c.get(f"/v1/jobs/{mine['id']}/result", headers=bearer(alice)).status_code == 404


def test_no_wrong_or_revoked_key_is_401_with_www_authenticate(tmp_path):
    with client(tmp_path, kinds=kinds()) as c:
        u = users_of(c)
        key = u.add("alice")
        other = u.new_key("alice")
        key_id, secret = split_key(key)
        wrong_secret = f"shimmy_{key_id}_{secret[:-1]}{'A' if secret[-1] != 'A' else 'B'}"
        unknown_id = f"shimmy_{'0' * 12}_{secret}"
        for path in ("/v1/jobs", f"/v1/jobs/{uuid.uuid4().hex}"):
            assert_401(c.get(path), invalid=False)
            assert_401(c.get(path, headers={"Authorization": "Basic YWxpY2U6eA=="}), False)
            for bad in ("garbage", wrong_secret, unknown_id, key + "x"):
                assert_401(c.get(path, headers=bearer(bad)), invalid=True)
        assert_401(c.post("/v1/test-slow", json={}), invalid=False)  # before the body is read
        assert_401(c.post("/v1/test-slow", json={"steps": -1}), invalid=False)
        # public: the catalogue and health
        assert c.get("/v1/models").status_code == 200 and c.get("/healthz").status_code == 200

        assert c.get("/v1/jobs", headers=bearer(key)).status_code == 200  # verified (cached)
        assert u.revoke("alice", key_id) == 1
        assert_401(c.get("/v1/jobs", headers=bearer(key)), invalid=True)  # at once
        assert c.get("/v1/jobs", headers=bearer(other)).status_code == 200  # the other key
        u.revoke("alice")
        assert_401(c.get("/v1/jobs", headers=bearer(other)), invalid=True)


def test_keys_are_stored_only_as_salted_hashes(tmp_path):
    with client(tmp_path, kinds=kinds()) as c:
        u = users_of(c)
        keys = [u.add("alice"), u.new_key("alice"), u.add("root", "admin")]
        assert c.get("/v1/jobs", headers=bearer(keys[0])).status_code == 200
        db = c.app.state.service.store.url.removeprefix("sqlite:///")
        conn = sqlite3.connect(db)
        try:
            rows = conn.execute("SELECT id, user_name, hash FROM shimmy_api_keys").fetchall()
            dump = "\n".join(conn.iterdump())
        finally:
            conn.close()
    assert len(rows) == 3
    raw = b"".join(p.read_bytes() for p in (tmp_path / "data").glob("shimmy.db*"))
    salts = set()
    for key in keys:
        key_id, secret = split_key(key)
        assert key not in dump and secret not in dump
        assert secret.encode() not in raw and key.encode() not in raw  # WAL included
        (row,) = [r for r in rows if r[0] == key_id]
        algo, n, r_, p, salt, digest = row[2].split("$")
        assert algo == "scrypt" and int(n) >= 2**14 and len(digest) >= 43
        assert verify_secret(secret, row[2]) and not verify_secret(secret[::-1], row[2])
        salts.add(salt)
    assert len(salts) == 3  # a salt per key


def test_single_user_mode_and_a_locked_server(tmp_path):
    with client(tmp_path / "open", kinds=kinds()) as c:
        assert c.app.state.service.auth.mode() == "single-user"
        job = c.post("/v1/test-slow", json={"steps": 1, "dt": 0.0})
        assert job.status_code == 202 and job.json()["owner"] is None
        assert c.get("/v1/jobs").json()["total"] == 1
        assert_401(c.get("/v1/jobs", headers=bearer("shimmy_0123456789ab_" + "x" * 43)), True)
        key = users_of(c).add("alice")  # keys are required from the next request on
        assert c.app.state.service.auth.mode() == "keys"
        assert_401(c.get("/v1/jobs"), invalid=False)
        page = c.get("/v1/jobs", headers=bearer(key)).json()
        assert page["total"] == 0  # the single-user job has no owner: admins only
    with client(tmp_path / "locked", kinds=kinds(), open_without_users=False) as c:
        assert c.app.state.service.auth.mode() == "locked"
        r = c.get("/v1/jobs")
        assert_401(r, invalid=False)
        assert "no users" in r.json()["detail"]


def test_submission_rate_limit_per_key_is_429_with_retry_after(tmp_path):
    with client(tmp_path, kinds=kinds(), rate_limit_per_min=60.0, rate_limit_burst=3) as c:
        u = users_of(c)
        alice, alice2, bob = u.add("alice"), None, u.add("bob")
        alice2 = u.new_key("alice")
        codes = [
            c.post("/v1/test-slow", json={"steps": 1, "dt": 0.0}, headers=bearer(alice)).status_code
            for _ in range(3)
        ]
        assert codes == [202, 202, 202]
        r = c.post("/v1/sweeps", json={"model": "dual_axle_9dof"}, headers=bearer(alice))
        assert r.status_code == 429, r.text
        wait = int(r.headers["retry-after"])
        assert 1 <= wait <= 2 and "SHIMMY_RATE_LIMIT_PER_MIN" in r.json()["detail"]
        # a resubmission counts as a submission too
        r = c.post(f"/v1/jobs/{uuid.uuid4().hex}/resubmit", headers=bearer(alice))
        assert r.status_code == 429
        # other keys have buckets of their own; reads are never limited
        assert submit(c, bob, steps=1, dt=0.0)
        assert submit(c, alice2, steps=1, dt=0.0)
        assert c.get("/v1/jobs", headers=bearer(alice)).status_code == 200
        time.sleep(wait + 0.1)
        assert submit(c, alice, steps=1, dt=0.0)


def test_per_user_job_limit_is_429_with_retry_after(tmp_path):
    with client(tmp_path, kinds=kinds(), max_user_jobs=2) as c:
        u = users_of(c)
        alice, bob = u.add("alice"), u.add("bob")
        first = submit(c, alice, steps=500, dt=0.02)
        submit(c, alice, steps=500, dt=0.02)
        r = c.post("/v1/test-slow", json={"steps": 1}, headers=bearer(alice))
        assert r.status_code == 429 and int(r.headers["retry-after"]) > 0
        assert "SHIMMY_MAX_USER_JOBS" in r.json()["detail"]
        assert submit(c, bob, steps=1, dt=0.0)  # the limit is per user
        assert c.delete(f"/v1/jobs/{first['id']}", headers=bearer(alice)).status_code == 202
        wait_state(c, first["id"], headers=bearer(alice))
        assert submit(c, alice, steps=1, dt=0.0)


PREFLIGHT = {
    "Access-Control-Request-Method": "POST",
    "Access-Control-Request-Headers": "authorization,content-type",
}


def test_cors_is_closed_by_default_and_opens_only_for_listed_origins(tmp_path):
    with client(tmp_path / "closed", kinds=kinds()) as c:
        r = c.options("/v1/sweeps", headers={"Origin": "https://tools.example", **PREFLIGHT})
        assert "access-control-allow-origin" not in r.headers
        r = c.get("/v1/models", headers={"Origin": "https://tools.example"})
        assert r.status_code == 200 and "access-control-allow-origin" not in r.headers
    with client(tmp_path / "open", kinds=kinds(), cors_origins=("https://tools.example",)) as c:
        r = c.options("/v1/sweeps", headers={"Origin": "https://tools.example", **PREFLIGHT})
        assert r.status_code == 200
        assert r.headers["access-control-allow-origin"] == "https://tools.example"
        assert "authorization" in r.headers["access-control-allow-headers"].lower()
        r = c.options("/v1/sweeps", headers={"Origin": "https://evil.example", **PREFLIGHT})
        assert "access-control-allow-origin" not in r.headers
        r = c.get("/v1/models", headers={"Origin": "https://tools.example"})
        assert r.headers["access-control-allow-origin"] == "https://tools.example"


def test_openapi_declares_the_bearer_scheme_on_protected_operations(tmp_path):
    with client(tmp_path, kinds=kinds()) as c:
        doc = c.get("/openapi.json").json()
    scheme = doc["components"]["securitySchemes"]["ApiKey"]
    assert scheme["type"] == "http" and scheme["scheme"] == "bearer"
    protected, public = [], []
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            (protected if "security" in op else public).append(f"{method.upper()} {path}")
            if "security" in op:
                assert op["security"] == [{"ApiKey": []}]
                assert "401" in op["responses"], (method, path)
                assert "WWW-Authenticate" in op["responses"]["401"]["headers"]
            if method == "post":  # every submission is protected and rate limited
                assert "security" in op and "429" in op["responses"], path
    assert sorted(public) == ["GET /healthz", "GET /v1/models", "GET /v1/models/{model_name}"]
    assert "DELETE /v1/jobs/{job_id}" in protected and "GET /v1/jobs" in protected


def test_users_commands_print_a_key_once_and_revoke(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SHIMMY_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("DATABASE_URL", raising=False)
    assert shimmy(["users", "add", "alice"]) == 0
    out = capsys.readouterr()
    key = out.out.strip()
    assert split_key(key) and "shown only now" in out.err
    assert shimmy(["users", "add", "root", "--admin"]) == 0
    capsys.readouterr()
    assert shimmy(["users", "add", "alice"]) == 2  # names are unique
    assert "exists already" in capsys.readouterr().err
    assert shimmy(["users", "add", "bad name"]) == 2
    capsys.readouterr()
    assert shimmy(["users", "list"]) == 0
    listing = capsys.readouterr().out
    assert "alice" in listing and "engineer" in listing and "admin" in listing
    assert key not in listing and split_key(key)[0] in listing  # the key id, never the key
    assert shimmy(["users", "revoke", "alice"]) == 0
    assert "revoked user 'alice' (1 key)" in capsys.readouterr().out
    assert shimmy(["users", "key", "alice"]) == 2  # no new keys for a revoked user
    capsys.readouterr()
    assert shimmy(["users", "add", "alice"]) == 2  # nor the name for someone else
    capsys.readouterr()


@pytest.mark.parametrize("name", ["alice", "a.b-c_d@example.org", "X" * 64])
def test_user_names(tmp_path, name):
    with client(tmp_path, kinds=kinds()) as c:
        key = users_of(c).add(name)
        r = c.post("/v1/test-slow", json={"steps": 1, "dt": 0.0}, headers=bearer(key))
        assert r.json()["owner"] == name
