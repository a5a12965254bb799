"""The selector's HTTP API and its security (Starlette's TestClient; no browser)."""

import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

pytest.importorskip("starlette")

from starlette.testclient import TestClient  # noqa: E402

import toposlice  # noqa: E402
from toposlice.demo import sample_stacks  # noqa: E402
from toposlice.web import server as web_server  # noqa: E402
from toposlice.web.session import MESH_HEADER, SelectorSession, encode_mesh  # noqa: E402

from conftest import shared_file  # noqa: E402

TOKEN = "test-token-0123456789"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def ring_session(tmp_path_factory):
    path = tmp_path_factory.mktemp("sel") / "ring.topology.json"
    return SelectorSession(sample_stacks()["ring"], save_path=path)


@pytest.fixture()
def session(tmp_path):
    return SelectorSession(sample_stacks()["ring"], save_path=tmp_path / "ring.topology.json")


PAGE = {"/index.html": (b"<!doctype html><title>t</title>", "text/html; charset=utf-8"),
        "/assets/app.js": (b"console.log(1)", "text/javascript; charset=utf-8")}


def client(session, host="127.0.0.1", port=None, **kw):
    app = web_server.create_app(session, TOKEN, port=port, static=PAGE)
    return TestClient(app, base_url=f"http://{host}" + (f":{port}" if port else ""), **kw)


# ---- security -------------------------------------------------------------------------------

@pytest.mark.parametrize("path", ["/", "/index.html", "/assets/app.js", "/api/stack", "/api/state", "/api/mesh",
                                  "/api/interspaces/0/candidates", "/api/topologies", "/no/such/thing"])
def test_every_request_without_the_token_is_refused(ring_session, path):
    c = client(ring_session)
    r = c.get(path)
    assert r.status_code == 403
    assert "token" in r.json()["error"]
    c.cookies.set(web_server.COOKIE, "wrong")
    r = c.get(path, headers={"Authorization": "Bearer wrong"})
    assert r.status_code == 403


@pytest.mark.parametrize("method,path", [("put", "/api/choices/0"), ("post", "/api/save"),
                                         ("post", "/api/constrain"), ("post", "/api/topologies/0")])
def test_changes_without_the_token_are_refused_and_change_nothing(session, method, path):
    c = client(session)
    before = session.version
    r = getattr(c, method)(path, json={"rank": 1, "components": 1})
    assert r.status_code == 403
    assert session.version == before
    assert not os.path.exists(session.save_path)


def test_the_first_load_sets_a_strict_cookie_and_drops_the_token_from_the_address(ring_session):
    c = client(ring_session)
    r = c.get(f"/?token={TOKEN}", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/"
    cookie = r.headers["set-cookie"]
    assert f"{web_server.COOKIE}={TOKEN}" in cookie
    assert "HttpOnly" in cookie and "samesite=strict" in cookie.lower()
    r = c.get("/")  # the client keeps the cookie
    assert r.status_code == 200 and r.text.startswith("<!doctype html>")
    assert c.get("/api/state").status_code == 200
    assert c.get("/assets/app.js").headers["content-type"].startswith("text/javascript")


def test_a_token_in_the_query_of_an_api_call_is_not_accepted(ring_session):
    assert client(ring_session).get(f"/api/state?token={TOKEN}").status_code == 403


def test_bearer_and_cookie_both_work(ring_session):
    c = client(ring_session)
    assert c.get("/api/state", headers=AUTH).status_code == 200
    c2 = client(ring_session)
    c2.cookies.set(web_server.COOKIE, TOKEN)
    assert c2.get("/api/state").status_code == 200


def test_the_token_is_compared_in_constant_time(ring_session, monkeypatch):
    seen = []
    real = web_server.secrets.compare_digest

    def spy(a, b):
        seen.append((a, b))
        return real(a, b)

    monkeypatch.setattr(web_server.secrets, "compare_digest", spy)
    c = client(ring_session)
    assert c.get("/api/state", headers={"Authorization": "Bearer nope"}).status_code == 403
    assert c.get("/api/state", headers=AUTH).status_code == 200
    assert (b"nope", TOKEN.encode()) in seen and (TOKEN.encode(), TOKEN.encode()) in seen


@pytest.mark.parametrize("host", ["evil.example", "127.0.0.1.evil.example", "attacker:80", "10.0.0.1", "[::1]"])
def test_another_host_header_is_refused_even_with_the_token(ring_session, host):
    c = client(ring_session)
    r = c.get("/api/state", headers=dict(AUTH, host=host))
    assert r.status_code == 403
    assert "127.0.0.1 and localhost" in r.json()["error"]


def test_localhost_and_the_right_port_are_accepted_another_port_is_not(ring_session):
    assert client(ring_session, host="localhost").get("/api/state", headers=AUTH).status_code == 200
    c = client(ring_session, port=8123)
    assert c.get("/api/state", headers=AUTH).status_code == 200
    assert c.get("/api/state", headers=dict(AUTH, host="127.0.0.1:9999")).status_code == 403
    assert c.get("/api/state", headers=dict(AUTH, host="localhost:8123")).status_code == 200


@pytest.mark.parametrize("path,auth", [("/api/state", True), ("/api/state", False), ("/", True),
                                       ("/assets/app.js", True), ("/nothing", True), ("/api/mesh", True)])
def test_every_response_has_a_strict_content_security_policy(ring_session, path, auth):
    r = client(ring_session).get(path, headers=AUTH if auth else {})
    csp = r.headers["content-security-policy"]
    assert "default-src 'none'" in csp and "script-src 'self'" in csp and "frame-ancestors 'none'" in csp
    assert "unsafe-inline" not in csp and "unsafe-eval" not in csp
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["referrer-policy"] == "no-referrer"


@pytest.mark.parametrize("path", ["/../../../etc/passwd", "/assets/../server.py", "/%2e%2e/%2e%2e/etc/passwd",
                                  "/assets/..%2f..%2fserver.py", "/server.py", "/static/index.html"])
def test_no_path_from_the_client_is_opened(ring_session, path, monkeypatch):
    opened = []
    real_open = open

    def spy(file, *a, **k):
        opened.append(file)
        return real_open(file, *a, **k)

    monkeypatch.setattr("builtins.open", spy)
    r = client(ring_session).get(path, headers=AUTH)
    assert r.status_code == 404
    assert "root:" not in r.text
    assert not opened


def test_the_assets_are_read_once_at_start(tmp_path):
    (tmp_path / "assets").mkdir()
    (tmp_path / "index.html").write_text("<!doctype html>")
    (tmp_path / "assets" / "a.js").write_text("x")
    files = web_server.static_files(tmp_path)
    assert set(files) == {"/index.html", "/assets/a.js"}
    assert files["/assets/a.js"] == (b"x", "text/javascript; charset=utf-8")
    assert web_server.static_files(tmp_path / "missing") == {}


def test_serve_binds_127_0_0_1_only_and_prints_the_address_first(ring_session):
    lines, box, ev = [], {}, threading.Event()

    def ready(server):
        box["server"] = server
        ev.set()

    th = threading.Thread(target=web_server.serve, args=(ring_session,),
                          kwargs=dict(open_browser=False, token=TOKEN, announce=lines.append, ready=ready), daemon=True)
    th.start()
    assert ev.wait(20)
    try:
        assert lines and lines[0].startswith("toposlice selector: http://127.0.0.1:")
        assert lines[0].endswith(f"/?token={TOKEN}")
        port = int(lines[0].split(":")[3].split("/")[0])
        addrs = [s.getsockname() for srv in box["server"].servers for s in srv.sockets]
        assert addrs and all(a[0] == "127.0.0.1" for a in addrs)
        req = urllib.request.Request(f"http://127.0.0.1:{port}/api/state", headers=AUTH)
        with urllib.request.urlopen(req, timeout=10) as r:
            assert json.loads(r.read())["version"] == ring_session.version
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state", timeout=10)
        assert e.value.code == 403
        # another address of this machine does not reach it
        try:
            other = socket.gethostbyname(socket.gethostname())
        except OSError:
            other = None
        if other and not other.startswith("127."):
            with pytest.raises(OSError):
                socket.create_connection((other, port), timeout=2).close()
    finally:
        box["server"].should_exit = True
        th.join(10)


# ---- the API --------------------------------------------------------------------------------

def test_stack_lists_slices_and_interspaces(ring_session):
    doc = client(ring_session).get("/api/stack", headers=AUTH).json()
    st = ring_session.stack
    assert len(doc["slices"]) == len(st.slices) and len(doc["interspaces"]) == len(st.slices) - 1
    s0 = doc["slices"][0]
    assert s0["z"] == pytest.approx(st.slices[0].z) and s0["tree"] == list(st.slices[0].contour_tree())
    assert np.allclose(s0["contours"][0], st.slices[0].contours[0], atol=1e-3)
    for it, raw in zip(doc["interspaces"], st.interspaces):
        assert it["lower"] == len(raw.lower) and it["upper"] == len(raw.upper)
        assert isinstance(it["count"], str) and int(it["count"]) == sum(raw.census().values())
        assert it["chosen_rank"] == 0  # the automatic choice is the top-ranked
        assert it["z"] == pytest.approx([raw.lower.z, raw.upper.z])
        if len(it["best_costs"]) == 2:
            assert it["best_costs"][0] <= it["best_costs"][1]


def test_candidates_are_ranked_with_their_singular_points_placed(ring_session):
    c = client(ring_session)
    st = ring_session.stack
    for i in range(len(st.slices) - 1):
        doc = c.get(f"/api/interspaces/{i}/candidates?k=5", headers=AUTH).json()
        want = st.interspaces[i].ranked(5)
        assert [x["rank"] for x in doc["candidates"]] == list(range(len(want.candidates)))
        assert [x["cost"] for x in doc["candidates"]] == pytest.approx([w.cost for w in want.candidates])
        assert [x["components"] for x in doc["candidates"]] == [[[list(a), list(b)] for a, b in w.components]
                                                                 for w in want.candidates]
        assert sum(x["chosen"] for x in doc["candidates"]) == 1 and doc["candidates"][0]["chosen"]
        for x in doc["candidates"]:
            assert len(x["places"]) == x["singularities"] == len(x["singular_points"])
            assert x["words"]["components"]
    i = next(i for i in range(len(st.slices) - 1) if len(st.interspaces[i].census()) > 1)
    s = sorted(st.interspaces[i].census())[-1]
    doc = c.get(f"/api/interspaces/{i}/candidates?k=3&singularities={s}", headers=AUTH).json()
    assert doc["singularities"] == s and all(x["singularities"] == s for x in doc["candidates"])


@pytest.mark.parametrize("query,status", [("k=0", 400), ("k=abc", 400), ("k=100000", 400),
                                          ("singularities=-1", 400), ("singularities=x", 400)])
def test_bad_candidate_queries_get_400(ring_session, query, status):
    r = client(ring_session).get(f"/api/interspaces/0/candidates?{query}", headers=AUTH)
    assert r.status_code == status and r.json()["error"]


def test_a_missing_interspace_gets_404(ring_session):
    c = client(ring_session)
    assert c.get("/api/interspaces/999/candidates", headers=AUTH).status_code == 404
    assert c.get("/api/interspaces/x/candidates", headers=AUTH).status_code == 400
    assert c.put("/api/choices/999", json={"rank": 0}, headers=AUTH).status_code == 404


def test_choosing_rebuilds_exactly_the_surface_of_the_choices(session):
    c = client(session)
    st = session.stack
    i = next(i for i, it in enumerate(st.interspaces) if len(it.ranked(2).candidates) > 1)
    v0 = c.get("/api/state", headers=AUTH).json()["version"]
    doc = c.put(f"/api/choices/{i}", json={"rank": 1}, headers=AUTH).json()
    assert doc["version"] == v0 + 1 and doc["choices"][i] == 1
    assert doc == c.get("/api/state", headers=AUTH).json()
    choices = [it.ranked(2).candidates[1 if k == i else 0] for k, it in enumerate(st.interspaces)]
    full = toposlice.reconstruct(st, choices)
    assert doc["volume_mm3"] == pytest.approx(full.volume, rel=1e-12)
    assert (doc["components"], doc["genus"]) == (full.report.components, full.report.genus)
    raw = c.get("/api/mesh", headers=AUTH).content
    magic, version, nv, nf, nc = MESH_HEADER.unpack_from(raw)
    assert (magic, version, nv, nf, nc) == (b"TSM1", doc["version"], len(full.vertices), len(full.faces),
                                            full.report.components)
    verts = np.frombuffer(raw, "<f4", 3 * nv, MESH_HEADER.size).reshape(-1, 3)
    faces = np.frombuffer(raw, "<u4", 3 * nf, MESH_HEADER.size + 12 * nv).reshape(-1, 3)
    assert np.array_equal(verts, full.vertices.astype(np.float32)) and np.array_equal(faces, full.faces)
    labels = np.frombuffer(raw, "<u4", nv, MESH_HEADER.size + 12 * nv + 12 * nf)
    assert set(labels[full.faces.reshape(-1)].tolist()) == set(range(nc))
    # choosing it again changes nothing
    assert c.put(f"/api/choices/{i}", json={"rank": 1}, headers=AUTH).json()["version"] == doc["version"]


@pytest.mark.parametrize("body", [{}, {"rank": "1"}, {"rank": True}, {"rank": 1.5}, {"rank": 0, "singularities": "a"},
                                  [1], "x"])
def test_bad_choice_bodies_get_400_and_change_nothing(session, body):
    c = client(session)
    before = session.version
    r = c.put("/api/choices/0", content=json.dumps(body), headers=AUTH)
    assert r.status_code == 400 and r.json()["error"]
    assert session.version == before


def test_rank_out_of_range_names_what_exists(session):
    r = client(session).put("/api/choices/0", json={"rank": 150}, headers=AUTH)
    assert r.status_code == 404 and "candidate(s)" in r.json()["error"] and "0-based" in r.json()["error"]
    r = client(session).put("/api/choices/0", content=b"{not json", headers=AUTH)
    assert r.status_code == 400 and "JSON" in r.json()["error"]


def test_mesh_kinds(ring_session):
    c = client(ring_session)
    a = c.get("/api/mesh", headers=AUTH).content
    b = c.get("/api/mesh?kind=initial", headers=AUTH).content
    assert a[:4] == b[:4] == b"TSM1" and a != b
    r = c.get("/api/mesh?kind=wire", headers=AUTH)
    assert r.status_code == 400 and "'smoothed'" in r.json()["error"]


def test_encode_mesh_layout():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [5, 5, 5], [6, 5, 5], [5, 6, 5], [5, 5, 6.0]])
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    raw = encode_mesh(v, np.vstack([f, f + 4]), 4)
    assert MESH_HEADER.unpack_from(raw) == (b"TSM1", 4, 8, 8, 2)
    labels = np.frombuffer(raw, "<u4", 8, MESH_HEADER.size + 12 * 8 + 12 * 8)
    assert labels.tolist() == [0, 0, 0, 0, 1, 1, 1, 1]


def test_constrain_applies_the_best_topology_or_says_why_not(session):
    c = client(session)
    st = session.stack
    best = st.best_topology(components=1, genus=0)
    doc = c.post("/api/constrain", json={"components": 1, "genus": 0}, headers=AUTH).json()
    assert (doc["components"], doc["genus"]) == (1, 0)
    assert [x["components"] for x in doc["chosen"]] == [[[list(a), list(b)] for a, b in ch.components]
                                                        for ch in best.topology.choices]
    r = c.post("/api/constrain", json={"components": 1, "genus": 500}, headers=AUTH)
    assert r.status_code == 422
    with pytest.raises(toposlice.InfeasibleConstraintError) as e:
        st.best_topology(components=1, genus=500)
    assert r.json()["error"] == str(e.value)
    for body in ({}, {"components": "one"}, {"genus": -1}, {"components": 0}):
        r = c.post("/api/constrain", json=body, headers=AUTH)
        assert r.status_code == 400, body


def test_whole_stack_topologies_can_be_applied(session):
    c = client(session)
    tops = c.get("/api/topologies?k=3", headers=AUTH).json()["topologies"]
    want = session.stack.topologies(3)
    assert [(t["components"], t["genus"]) for t in tops] == [(w.components, w.genus) for w in want]
    assert [t["cost"] for t in tops] == pytest.approx([w.cost for w in want])
    doc = c.post("/api/topologies/1", headers=AUTH).json()
    assert (doc["components"], doc["genus"]) == (want[1].components, want[1].genus)
    assert c.post("/api/topologies/99", headers=AUTH).status_code == 404
    assert c.get("/api/topologies?k=0", headers=AUTH).status_code == 400


def test_save_writes_the_fixed_file_and_it_replays_the_surface(session):
    c = client(session)
    st = session.stack
    i = next(i for i, it in enumerate(st.interspaces) if len(it.ranked(2).candidates) > 1)
    c.put(f"/api/choices/{i}", json={"rank": 1}, headers=AUTH)
    r = c.post("/api/save", json={"path": "/tmp/elsewhere.json"}, headers=AUTH)
    assert r.status_code == 200 and r.json()["path"] == str(session.save_path)
    assert not os.path.exists("/tmp/elsewhere.json")
    again = toposlice.reconstruct(st, str(session.save_path))
    mine = session.reconstruction
    assert np.array_equal(again.vertices, mine.vertices) and np.array_equal(again.faces, mine.faces)


def test_a_page_that_was_not_built_says_so(ring_session):
    c = TestClient(web_server.create_app(ring_session, TOKEN, static={}), base_url="http://127.0.0.1")
    r = c.get("/", headers=AUTH)
    assert r.status_code == 503 and "make build" in r.text


def test_the_session_refuses_a_single_slice():
    st = toposlice.ContourStack.from_slices([(0.0, [[[0, 0], [1, 0], [1, 1]]])])
    with pytest.raises(toposlice.ArgumentError, match="two slices"):
        SelectorSession(st)


def test_heart_session_starts_at_the_automatic_surface(tmp_path):
    st = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Heart")
    s = SelectorSession(st, save_path=tmp_path / "h.json")
    auto = toposlice.reconstruct(st)
    state = s.state()
    assert state["volume_mm3"] == pytest.approx(auto.volume, rel=1e-12)
    assert state["choices"] == [0] * len(st.interspaces)
    assert s.overview()["name"] == "Heart"


# ---- the command ----------------------------------------------------------------------------

def run_cli(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "toposlice", *args], capture_output=True, text=True, timeout=timeout)


def test_select_missing_input_exits_2():
    r = run_cli("select", "/no/such/file.json", "--no-browser")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def test_select_port_in_use_exits_2(tmp_path):
    st = sample_stacks()["ring"]
    p = tmp_path / "ring.json"
    st.save(p)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        r = run_cli("select", str(p), "--no-browser", "--port", str(port),
                    "--save-topology", str(tmp_path / "t.json"))
    assert r.returncode == 2 and f"127.0.0.1:{port}" in r.stderr and "Traceback" not in r.stderr


def test_select_bad_save_path_exits_2(tmp_path):
    p = tmp_path / "ring.json"
    sample_stacks()["ring"].save(p)
    r = run_cli("select", str(p), "--no-browser", "--save-topology", str(tmp_path / "nodir" / "t.json"))
    assert r.returncode == 2 and "--save-topology" in r.stderr


def test_select_serves_until_interrupted(tmp_path):
    import signal

    p = tmp_path / "ring.json"
    sample_stacks()["ring"].save(p)
    proc = subprocess.Popen([sys.executable, "-m", "toposlice", "select", str(p), "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        first = proc.stdout.readline().strip()
        assert first.startswith("toposlice selector: http://127.0.0.1:") and "?token=" in first
        url = first.split(": ", 1)[1]
        base, token = url.split("/?token=")
        for _ in range(100):
            try:
                req = urllib.request.Request(base + "/api/save", method="POST",
                                             headers={"Authorization": f"Bearer {token}"})
                with urllib.request.urlopen(req, timeout=5) as r:
                    saved = json.loads(r.read())["path"]
                break
            except urllib.error.URLError:
                time.sleep(0.1)
        assert saved == str(tmp_path / "ring.topology.json") and os.path.exists(saved)
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def test_interspaces_to_check_follow_the_confidence(ring_session):
    from toposlice.web.session import CONFIDENCE_THRESHOLD

    doc = client(ring_session).get("/api/stack", headers=AUTH).json()
    contexts = ring_session.stack.ranked_in_context()
    chosen = ring_session.choices
    for it, raw, ctx, c in zip(doc["interspaces"], ring_session.stack.interspaces, contexts, chosen):
        want = raw.ranked(20).confidence
        assert it["confidence"] == pytest.approx(want)
        assert it["close_call"] == (want is not None and want < CONFIDENCE_THRESHOLD)
        assert it["context_confidence"] == pytest.approx(ctx.confidence)
        if c.components == ctx.best.components:  # the automatic choice: its confidence in context says
            assert it["ambiguous"] == (ctx.confidence < CONFIDENCE_THRESHOLD)
        else:
            assert it["ambiguous"] == (it["close_call"] or it["chosen_rank"] != 0)
