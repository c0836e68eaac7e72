"""Hostile requests: traversal, SQL in names, huge or non-finite numbers, bytes that are not
UTF-8, and a flood. Each gets the right status, no file content, no traceback, and the
service keeps serving."""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from pathlib import Path
from urllib.parse import quote, urlsplit

import pytest

from mdb.ingest import IngestOptions, ingest
from mdb.store import Store
from tests.web.conftest import ROOT, validate

#: What must never appear in a response body.
LEAKS = (b"root:x:0:0", b"SQLite format 3", b"Traceback", b'File "/', b"BEGIN PRIVATE")

TRAVERSALS = [
    "../../../../etc/passwd",
    "..%2F..%2F..%2F..%2Fetc%2Fpasswd",
    "%2e%2e%2f%2e%2e%2f%2e%2e%2fetc%2fpasswd",
    "%2E%2E/%2E%2E/etc/passwd",
    "%2Fetc%2Fpasswd",
    "/etc/passwd",
    "..%00",
    "..%2F..%2Fmdb.sqlite%00.json",
    "....//....//etc/passwd",
    "%252e%252e%252fetc%252fpasswd",
    "..\\..\\etc\\passwd",
    "file:%2F%2F%2Fetc%2Fpasswd",
]


def clean(body: bytes) -> None:
    for leak in LEAKS:
        assert leak not in body, leak


def raw_request(base: str, target: bytes, *, timeout: float = 10.0) -> tuple[int, bytes]:
    """Send ``GET target`` as raw bytes (no client normalises it); status and body."""
    url = urlsplit(base)
    with socket.create_connection((url.hostname, url.port), timeout=timeout) as s:
        head = b" HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
        s.sendall(b"GET " + target + head)
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1]) if head.startswith(b"HTTP/") else 0
    return status, body


def still_serving(client) -> None:
    r = client.get("/clips.json")
    assert r.status_code == 200 and r.json()["total"] == 5


# --------------------------------------------------------------- traversal, in every place


@pytest.mark.parametrize("evil", TRAVERSALS)
@pytest.mark.parametrize(
    "template",
    [
        "/clips/{e}",
        "/clips/{e}.json",
        "/clips/{e}/similar.json",
        "/clips/{e}/segments.json?start=0&end=1",
        "/clips/{e}/fig2.png",
        "/clips/{e}/video.mp4",
        "/clips/{e}/capture",
        "/clips/{e}/samples.csv",
        "/clips/{e}/targets.json",
        "/clips/gait/{e}",
        "/static/{e}",
        "/static/vendor/{e}",
        "/{e}",
    ],
)
def test_traversal_in_the_path(web_server, template, evil):
    status, body = raw_request(web_server, template.format(e=evil).encode())
    assert status in (400, 404), (status, body[:200])
    clean(body)


@pytest.mark.parametrize("evil", TRAVERSALS)
@pytest.mark.parametrize(
    "template",
    [
        "/clips.json?after={e}",
        "/clips.json?q={e}",
        "/clips.json?format={e}",
        "/clips.json?folder={e}",
        "/clips.json?limit={e}",
        "/clips.json?rate={e}",
        "/clips/gait.json?max_samples={e}",
        "/clips/gait/similar.json?k={e}",
        "/clips/gait/similar.json?rerank={e}",
        "/clips/gait/segments.json?start={e}&end=2",
        "/compose.json?item=gait&item={e}",
        "/compose.json?item={e}&item=like:{e}",
        "/compose/video.mp4?item=gait&item={e}",
        "/compose.csv?item=gait&item={e}",
        "/compose/check.json?item={e}",
        "/clips.json?sort={e}",
        "/clips.json?sort=rms&after={e}",
    ],
)
def test_traversal_in_the_query(client, schemas, template, evil):
    r = client.get(template.format(e=quote(evil, safe="%/")))
    assert r.status_code in (200, 400, 404), r.text
    clean(r.content)
    if r.status_code != 200:
        validate(r.json(), schemas["error"])
    elif "clips.json" in template:  # a filter or cursor that matches nothing, or everything
        assert r.json()["total"] in (0, 5)


def test_static_files_stay_inside_their_folder(client):
    assert client.get("/static/../../../etc/passwd").status_code == 404
    r = client.get("/static/..%2f..%2f..%2fmdb.sqlite")
    assert r.status_code == 404
    clean(r.content)


# --------------------------------------------------------------------- SQL, quotes


@pytest.mark.parametrize(
    "name",
    [
        "x' OR '1'='1",
        '"; DROP TABLE tracks; --',
        "gait' --",
        "gait'); DELETE FROM tracks; --",
        "%' OR 1=1 --",
        'gait" OR ""="',
    ],
)
def test_sql_in_names_is_an_unknown_clip(client, schemas, name):
    key = quote(name, safe="")
    for url in (f"/clips/{key}.json", f"/clips/{key}/similar.json", f"/clips/{key}/video.mp4"):
        r = client.get(url)
        assert r.status_code == 404, url
        validate(r.json(), schemas["error"])
        assert r.json()["error"].startswith("no clip ")
    for url in (f"/clips.json?q={key}", f"/clips.json?format={key}", f"/clips.json?after={key}"):
        r = client.get(url)
        assert r.status_code == 200
        assert r.json()["total"] in (0, 5)
    r = client.get(f"/compose.json?item=gait&item={key}")
    assert r.status_code in (400, 404)
    still_serving(client)


# --------------------------------------------------------------------- numbers


@pytest.mark.parametrize(
    "url",
    [
        "/clips/gait/similar.json?k=1000000000000000000000000000000",
        "/clips/gait/similar.json?k=-1",
        "/clips/gait/similar.json?k=1e400",
        "/clips/gait/similar.json?k=0x10",
        "/clips/gait/similar.json?k=" + "9" * 5000,
        "/clips/gait/segments.json?start=-0.5&end=1",
        "/clips/gait/segments.json?start=nan&end=nan",
        "/clips/gait/segments.json?start=-inf&end=inf",
        "/clips/gait/segments.json?start=1e400&end=1e401",
        "/clips/gait/segments.json?start=2&end=1e308",
        "/clips/gait/segments.json?start=2&end=2",
        "/clips/gait.json?max_samples=-1",
        "/clips/gait.json?max_samples=1e9",
        "/clips.json?limit=1000000",
        "/clips.json?rate=inf",
    ],
)
def test_bad_numbers_are_400(client, schemas, url):
    r = client.get(url)
    assert r.status_code == 400, r.text
    validate(r.json(), schemas["error"])
    clean(r.content)


def test_overlong_query_string_is_400(client, schemas):
    r = client.get("/clips.json?q=" + "a" * 20000)
    assert r.status_code == 400
    validate(r.json(), schemas["error"])


# --------------------------------------------------------------------- not UTF-8


@pytest.mark.parametrize(
    "target",
    [
        b"/clips/%FF%FE.json",
        b"/clips/%C3%28/similar.json",
        b"/clips/\xff\xfe.json",
        b"/clips/gait.json?max_samples=\xff",
        b"/clips.json?q=\xff\xfe",
        b"/clips.json?after=%FF",
        b"/compose.json?item=gait&item=%FF%FE",
        b"/static/\xff",
        b"/\xc0\xaf\xc0\xaf/etc/passwd",
    ],
)
def test_bytes_that_are_not_utf8(web_server, client, target):
    status, body = raw_request(web_server, target)
    assert status in (200, 400, 404), (status, body[:200])
    clean(body)
    if status == 200:
        assert target.startswith(b"/clips.json")
    still_serving(client)


ODD_NAMES = [
    b"it's; DROP TABLE tracks;--",
    b'say "hello" %s ?',
    b"bad\xff\xfename",
    b"sp ace:1-2",  # reads as a part of clip "sp ace"
    b"odd:3-1",  # reads as an empty part
]


@pytest.fixture(scope="module")
def odd_client(tmp_path_factory, web_static):
    """A service over clips whose names hold quotes, SQL, spaces and bytes not UTF-8."""
    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    folder = tmp_path_factory.mktemp("odd")
    examples = ROOT / "examples" / "captures"
    for i, name in enumerate(ODD_NAMES):
        target = os.fsencode(folder) + b"/" + name.replace(b"/", b"_") + b".c3d"
        shutil.copy(examples / ("gait.c3d" if i % 2 else "pig_motion.c3d"), target)
        with open(target, "ab") as f:
            f.write(b"\n" * (i + 1))  # distinct bytes, so none is skipped as a copy
    db = folder / "odd.sqlite"
    with Store(db) as store:
        summary = ingest(store, [folder], IngestOptions(workers=1))
    assert not summary.failed, summary.failed
    app = create_app(db, cache_dir=folder / "cache", static_dir=web_static)
    with TestClient(app, base_url="http://localhost") as c:
        yield c


def test_odd_names_are_listed_and_opened_by_key(odd_client, schemas):
    body = odd_client.get("/clips.json").json()
    validate(body, schemas["clips"])
    names = {os.fsencode(os.fsdecode(c["key"].encode())) for c in body["clips"]}
    stored = {n.replace(b"/", b"_") for n in ODD_NAMES}
    from urllib.parse import unquote_to_bytes

    assert {unquote_to_bytes(c["key"]) for c in body["clips"]} == stored
    assert names  # keys are ASCII
    shown = {c["name"] for c in body["clips"]}
    assert "bad\\xff\\xfename" in shown  # displayed with escapes
    for c in body["clips"]:
        key = c["key"]
        assert key.isascii() and "/" not in key
        r = odd_client.get(f"/clips/{key}.json?max_samples=5")
        assert r.status_code == 200, (c["name"], r.text)
        validate(r.json(), schemas["clip"])
        assert r.json()["key"] == key and r.json()["name"] == c["name"]
        r = odd_client.get(f"/clips/{key}/similar.json?k=2")
        assert r.status_code == 200, r.text
        validate(r.json(), schemas["query"])
        for m in r.json()["results"]:
            assert odd_client.get(f"/clips/{m['key']}.json?max_samples=2").status_code == 200
        assert odd_client.get(f"/clips/{key}").status_code == 200
        paged = odd_client.get(f"/clips.json?after={key}").json()
        assert c["name"] not in [x["name"] for x in paged["clips"]]


def test_odd_names_page_in_order(odd_client):
    seen, url = [], "/clips.json?limit=1"
    while url:
        body = odd_client.get(url).json()
        seen += [c["key"] for c in body["clips"]]
        url = body["next"] and f"/clips.json?limit=1&after={body['next']}"
    assert len(seen) == len(set(seen)) == len(ODD_NAMES)


@pytest.mark.parametrize("name", ["sp ace:1-2", "odd:3-1"])
def test_a_part_like_name_is_still_a_whole_clip(odd_client, schemas, name):
    key = quote(name, safe="")
    r = odd_client.get(f"/clips/{key}/similar.json?k=2")
    assert r.status_code == 200, r.text
    validate(r.json(), schemas["query"])
    assert r.json()["query"] == name
    assert name not in [m["name"] for m in r.json()["results"]]
    start = odd_client.get(f"/clips/{key}.json?max_samples=2").json()["start_time"]
    r = odd_client.get(f"/clips/{key}/segments.json?start={start + 0.2}&end={start + 1.0}&k=1")
    assert r.status_code == 200, r.text
    assert r.json()["query"].startswith(name + ":")


# --------------------------------------------------------------------- a flood


def test_a_flood_on_loopback_is_answered_and_survived(web_server):
    """500 requests from 16 threads (a mix of cheap, query and bad ones) within a minute;
    each gets its status, and the service answers normally afterwards."""
    import httpx

    urls = [
        ("/clips.json?limit=2", 200),
        ("/clips/gait.json?max_samples=50", 200),
        ("/clips/gait/similar.json?k=3", 200),
        ("/clips/nope.json", 404),
        ("/clips/gait/similar.json?k=0", 400),
        ("/clips/%2e%2e%2fetc%2fpasswd.json", 404),
        ("/static/../../etc/passwd", 404),
        ("/nope", 404),
    ]
    n, workers = 500, 16
    results: list[tuple[str, int, int, bytes]] = []
    lock = threading.Lock()
    began = time.monotonic()

    def worker(w: int) -> None:
        with httpx.Client(base_url=web_server, timeout=30) as c:
            for i in range(w, n, workers):
                url, want = urls[i % len(urls)]
                r = c.get(url)
                with lock:
                    results.append((url, want, r.status_code, r.content))

    threads = [threading.Thread(target=worker, args=(w,)) for w in range(workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    elapsed = time.monotonic() - began
    assert len(results) == n
    assert elapsed < 60, elapsed
    for url, want, got, body in results:
        assert got == want, (url, got, body[:200])
        clean(body)
    with httpx.Client(base_url=web_server) as c:
        assert c.get("/clips.json").json()["total"] == 5
        assert c.get("/clips/gait/similar.json?k=2").status_code == 200


def test_many_connections_at_once(web_server):
    """100 sockets opened at once, each sending a request: all answered."""
    targets = [b"/clips.json?limit=1", b"/clips/gait.json?max_samples=2", b"/nope"] * 34
    out: list[int] = []
    lock = threading.Lock()

    def one(t: bytes) -> None:
        status, body = raw_request(web_server, t, timeout=30)
        clean(body)
        with lock:
            out.append(status)

    threads = [threading.Thread(target=one, args=(t,)) for t in targets]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert sorted(set(out)) == [200, 404]
    assert len(out) == len(targets)


def test_a_path_in_a_parameter_is_never_opened(client, tmp_path):
    """No parameter names a file: a real file's path, given everywhere, is just text."""
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    p = quote(str(secret), safe="")
    for url in (
        f"/clips/{p}.json",
        f"/clips.json?after={p}&q={p}&folder={p}",
        f"/compose.json?item={p}&item={p}",
        f"/clips/gait/segments.json?start={p}&end=1",
    ):
        r = client.get(url)
        assert b"TOP-SECRET" not in r.content
        assert r.status_code in (200, 400, 404)
    assert Path(secret).read_text() == "TOP-SECRET-CONTENT"


# ------------------------------------------------------------ the Host allow-list (rebinding)


def host_request(base: str, host: bytes | None) -> tuple[int, bytes]:
    """``GET /clips.json`` to the real server with this ``Host`` header (none for ``None``)."""
    url = urlsplit(base)
    with socket.create_connection((url.hostname, url.port), timeout=10) as s:
        head = b"" if host is None else b"Host: " + host + b"\r\n"
        s.sendall(b"GET /clips.json HTTP/1.1\r\n" + head + b"Connection: close\r\n\r\n")
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head_, _, body = data.partition(b"\r\n\r\n")
    return int(head_.split(b" ", 2)[1]), body


ALLOWED_HOSTS = [
    b"127.0.0.1",
    b"127.0.0.1:8765",
    b"localhost",
    b"LOCALHOST:80",
    b"localhost:65535",
    b"[::1]",
    b"[::1]:8765",
]
REFUSED_HOSTS = [
    b"evil.example",  # a rebinding page's own name
    b"evil.example:8765",
    b"127.0.0.1.evil.example",
    b"localhost.evil.example:8765",
    b"127.0.0.1.nip.io",
    b"evil-127.0.0.1",
    b"127.0.0.1:8765@evil.example",
    b"127.0.0.1:99999",  # not a port
    b"127.0.0.1:",  # an empty port
    b"127.0.0.1:abc",
    b"localhost.",  # the FQDN form, refused: no name other than the three
    b"0.0.0.0",
    b"127.1",
    b"[::1",
    b"::1",  # IPv6 must be bracketed in Host
    b"[::ffff:127.0.0.1]",
    b"[fe80::1]:8765",
    b"[::1]evil",
    b"",
]


@pytest.mark.parametrize("host", ALLOWED_HOSTS)
def test_loopback_hosts_are_answered(web_server, host):
    status, body = host_request(web_server, host)
    assert status == 200, (host, body[:200])


@pytest.mark.parametrize("host", REFUSED_HOSTS)
def test_other_hosts_are_421_with_a_json_error(web_server, schemas, host):
    import json

    status, body = host_request(web_server, host)
    if host == b"":  # an empty Host: uvicorn (h11) may refuse it first, with 400
        assert status in (400, 421), status
        if status == 400:
            return
    assert status == 421, (host, status)
    answer = json.loads(body)
    validate(answer, schemas["error"])
    assert "Host header refused" in answer["error"]
    clean(body)


def test_a_request_without_host_is_refused(web_server):
    url = urlsplit(web_server)
    with socket.create_connection((url.hostname, url.port), timeout=10) as s:
        s.sendall(b"GET /clips.json HTTP/1.0\r\n\r\n")  # HTTP/1.0 may leave Host out
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    assert data.split(b" ", 2)[1] == b"421"


def test_every_route_checks_the_host(client):
    for url in (
        "/",
        "/clips",
        "/clips/gait",
        "/clips/gait.json",
        "/clips/gait/fig2.png",
        "/static/app.css",
        "/compose.json?item=gait&item=pig_motion",
        "/clips/gait/capture",
        "/clips/gait/samples.csv",
        "/compose.c3d?item=gait&item=pig_motion",
        "/compose/check.json?item=gait",
        "/nope",
    ):
        r = client.get(url, headers={"host": "evil.example:8765"})
        assert r.status_code == 421, url
        assert r.headers["content-type"] == "application/json"
    drawing = {"points": [[0, 0], [1, 1], [2, 0], [3, 1], [4, 0]], "times": [0, 1, 2, 3, 4]}
    r = client.post("/sketch.json", json=drawing, headers={"host": "evil.example"})
    assert r.status_code == 421


@pytest.mark.parametrize("evil", TRAVERSALS)
def test_traversal_in_a_drawing(client, schemas, evil):
    """Strings where a drawing has numbers or options: one line, no file opened."""
    for body in (
        {"points": evil, "times": [0, 1]},
        {"points": [[0, 0], [1, 1]] * 5, "times": list(range(10)), "plane": evil},
        {"points": [[0, 0], [1, 1]] * 5, "times": list(range(10)), "size": evil},
        {evil: 1},
    ):
        r = client.post("/sketch.json", json=body)
        assert r.status_code in (200, 400), r.text
        clean(r.content)


def test_named_hosts_are_added_to_loopback(web_db, web_static, tmp_path):
    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    app = create_app(
        web_db, cache_dir=tmp_path, static_dir=web_static, allowed_hosts=["MDB.lan", "[fd00::5]"]
    )
    with TestClient(app, base_url="http://mdb.lan:8765") as c:
        assert c.get("/clips.json").status_code == 200
        for host in ("mdb.lan", "[fd00::5]:80", "localhost:1", "[::1]"):
            assert c.get("/clips.json", headers={"host": host}).status_code == 200, host
        for host in ("mdb.lan.evil.example", "evil.example", "[fd00::6]"):
            assert c.get("/clips.json", headers={"host": host}).status_code == 421, host


def test_serve_allows_its_host_and_allow_host(runner, web_db, monkeypatch):
    import uvicorn
    from starlette.testclient import TestClient

    from mdb.cli import main
    from tests.web.conftest import free_port

    ran: dict = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: ran.update(kw, app=app))
    args = ["serve", "--host", "0.0.0.0", "--port", str(free_port()), "--allow-host", "mdb.lan"]
    result = runner.invoke(main, ["--db", str(web_db), *args])
    assert result.exit_code == 0, result.output
    assert "must name 0.0.0.0, a loopback name or an --allow-host name" in result.output
    with TestClient(ran["app"], base_url="http://mdb.lan:8765") as c:
        assert c.get("/clips.json").status_code == 200
        assert c.get("/clips.json", headers={"host": "127.0.0.1:9"}).status_code == 200
        assert c.get("/clips.json", headers={"host": "evil.example"}).status_code == 421
