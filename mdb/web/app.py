"""The Starlette application of ``mdb serve``: a read-only web view of one database.

Routes (docs/web.md): the HTML shells ``/clips``, ``/clips/{key}``, ``/compose`` and their
JSON twins, similar clips and segments, figures, and playback videos with range requests.
Every request reads the database through a read-only SQLite connection of its worker thread
(sqlite3 connections are not shared between threads); blocking work (SQL, queries, figures,
renders) runs in Starlette's thread pool, never on the event loop. Nothing in a request
names a file: clip names are looked up in the store, media files are named by hashes.
"""

from __future__ import annotations

import html
import json
import logging
import os
import threading
from collections import OrderedDict
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import (
    FileResponse,
    HTMLResponse,
    JSONResponse,
    RedirectResponse,
    Response,
)
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from mdb.errors import InvalidInputError, MdbError, UnknownClipError
from mdb.items import Item, parse_item
from mdb.retrieval.sketch import PLANES
from mdb.store import Store, open_read_only, ready_for_reading
from mdb.web import downloads, media, views
from mdb.web.hosts import HostCheck, allowed_names
from mdb.web.listing import SORTS, Catalogue, ClipFilter
from mdb.web.names import name_of
from mdb.web.params import BadParameter, Busy, Params, RenderTooLong, parse_query
from mdb.web.ranges import file_response
from mdb.web.render_cache import RenderCache, RenderCancelled

log = logging.getLogger(__name__)

T = TypeVar("T")

STATIC = Path(__file__).with_name("static")
#: Bounds of the query parameters (contract: docs/web.md).
MAX_LIMIT = 500
MAX_K = 100
MAX_SAMPLES = 100_000
MAX_FRAMES = 2_000
MIN_ITEMS, MAX_ITEMS = 2, 8
#: The render cache's default size bound (``mdb serve --cache-limit``), bytes.
DEFAULT_CACHE_LIMIT = 2 * 2**30
#: Render jobs the service keeps made (see :meth:`Service.video_job`).
VIDEO_JOBS = 32
#: Skeleton answers kept (``Service.skeleton_json``): a few clips' worth, ~1-5 MB each.
SKELETONS = 16


class JsonResponse(JSONResponse):
    """JSON that may hold names with bytes that are not UTF-8 (escaped, never dropped)."""

    def render(self, content: Any) -> bytes:
        import json

        return json.dumps(
            content, ensure_ascii=True, allow_nan=False, separators=(",", ":")
        ).encode("ascii")


def error(status: int, message: str, **headers: str) -> JSONResponse:
    return JsonResponse({"error": message}, status_code=status, headers=headers or None)


@dataclass
class Service:
    """What the routes share: the database, per-thread stores, caches and settings."""

    db: Path
    cache: RenderCache
    video: media.VideoSettings
    static: Path

    def __post_init__(self) -> None:
        self._local = threading.local()
        self._catalogue: tuple[tuple[Any, ...], Catalogue] | None = None
        self._catalogue_lock = threading.Lock()
        self._jobs: OrderedDict[tuple[Any, ...], media.VideoJob] = OrderedDict()
        self._jobs_lock = threading.Lock()
        self._skeletons: OrderedDict[tuple[Any, ...], dict[str, Any]] = OrderedDict()

    def store(self) -> Store:
        """This thread's read-only store (opened on first use)."""
        store = getattr(self._local, "store", None)
        if store is None:
            store = open_read_only(self.db)
            self._local.store = store
        return store

    def checked(self, name: str) -> Store:
        """This thread's store, once ``name`` is known to be a stored clip (else a quick
        :class:`UnknownClipError` with suggestions)."""
        store = self.store()
        views.check_clip(store, name)
        return store

    def state(self, store: Store) -> tuple[Any, ...]:
        """What changes when the database does: its descriptor generation and the file
        states of the database and its write-ahead log."""
        files: list[tuple[int, int] | None] = []
        for suffix in ("", "-wal"):
            try:
                st = os.stat(f"{self.db}{suffix}")
                files.append((st.st_mtime_ns, st.st_size))
            except OSError:
                files.append(None)
        return (store.generation(), *files)

    def catalogue(self, store: Store) -> Catalogue:
        """The clip catalogue, read again when the database has changed."""
        state = self.state(store)
        held = self._catalogue
        if held is not None and held[0] == state:
            return held[1]
        with self._catalogue_lock:  # one thread reads it; the others wait for it
            held = self._catalogue
            if held is not None and held[0] == state:
                return held[1]
            with store.snapshot():
                state = self.state(store)
                cat = Catalogue.of(store)
            self._catalogue = (state, cat)
            return cat

    def skeleton_json(self, name: str, max_frames: int) -> dict[str, Any]:
        """``/clips/{key}/skeleton.json``, kept for the last SKELETONS clips per database
        state and capture file state: from the capture file it is a whole read of the file
        (a C3D in a child process), and the page asks again for each comparison."""
        from mdb.web.skeleton import clip_skeleton

        store = self.checked(name)
        clip = store.clip(name)
        try:  # a capture file changed, removed or put back since is read again
            st = os.stat(clip.path)
            file: tuple[int, int] | None = (st.st_mtime_ns, st.st_size)
        except OSError:
            file = None
        key = (self.state(store), name, max_frames, file)
        with self._jobs_lock:
            held = self._skeletons.get(key)
            if held is not None:
                self._skeletons.move_to_end(key)
                return held
        answer = clip_skeleton(store, clip, max_frames=max_frames).to_json()
        with self._jobs_lock:
            self._skeletons[key] = answer
            while len(self._skeletons) > SKELETONS:
                self._skeletons.popitem(last=False)
        return answer

    def video_job(
        self, what: tuple[Any, ...], make: Callable[[Store], media.VideoJob]
    ) -> media.VideoJob:
        """The render job of ``what`` (a clip, a composition), made once per database state:
        the page polls a render's progress every 400 ms, and making the job reads the clip's
        tracks or composes (queries included) before it can name the video."""
        store = self.store()
        key = (self.state(store), what)
        with self._jobs_lock:
            job = self._jobs.get(key)
            if job is not None:
                self._jobs.move_to_end(key)
                return job
        job = make(store)
        with self._jobs_lock:
            self._jobs[key] = job
            while len(self._jobs) > VIDEO_JOBS:
                self._jobs.popitem(last=False)
        return job


# -------------------------------------------------------------------------- helpers


def disposition(filename: str) -> str:
    """A ``Content-Disposition: attachment`` value for any file name (RFC 6266: an ASCII
    fallback and the UTF-8 name)."""
    from urllib.parse import quote

    fallback = "".join(c if 32 <= ord(c) < 127 and c not in '"\\' else "_" for c in filename)
    encoded = quote(filename.encode("utf-8", "surrogateescape"), safe="")
    return f"attachment; filename=\"{fallback}\"; filename*=UTF-8''{encoded}"


def attachment(download: downloads.Download) -> Response:
    """A download as a response the browser saves under its file name."""
    return Response(
        download.body,
        media_type=download.media_type,
        headers={"Content-Disposition": disposition(download.filename)},
    )


def _params(request: Request) -> Params:
    return Params(parse_query(request.scope.get("query_string", b"")))


def _raw_path(request: Request) -> bytes:
    raw = request.scope.get("raw_path")
    if raw is None:  # a server that does not pass it: re-encode the decoded path
        from urllib.parse import quote

        raw = quote(request.scope["path"], safe="/").encode("ascii")
    root = request.scope.get("root_path", "").encode("latin-1")
    raw = bytes(raw)
    return raw[len(root) :] if root and raw.startswith(root) else raw


async def _blocking(func: Callable[..., T], *args: Any) -> T:
    return await run_in_threadpool(func, *args)


def _shell(service: Service, page: str) -> Response:
    path = service.static / page
    if not path.is_file():
        log.error("the page %s is missing from %s", page, service.static)
        return error(500, "internal error")
    return FileResponse(path, media_type="text/html", headers={"Cache-Control": "no-cache"})


# ---------------------------------------------------------------------- the routes


async def home(request: Request) -> Response:
    return RedirectResponse("/clips", status_code=307)


async def clips_page(request: Request) -> Response:
    return _shell(request.app.state.service, "clips.html")


#: Largest body a ``POST /sketch.json`` may send, bytes.
MAX_SKETCH_BYTES = 1 << 20


async def sketch_json(request: Request) -> Response:
    service: Service = request.app.state.service
    if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
        return error(415, "send the drawing as application/json")
    declared = request.headers.get("content-length")
    if declared is not None and (not declared.isdigit() or int(declared) > MAX_SKETCH_BYTES):
        return error(413, f"a drawing is at most {MAX_SKETCH_BYTES} bytes")
    raw = b""
    async for chunk in request.stream():
        raw += chunk
        if len(raw) > MAX_SKETCH_BYTES:
            return error(413, f"a drawing is at most {MAX_SKETCH_BYTES} bytes")
    try:
        body = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadParameter(f"the drawing is not JSON ({exc})") from None
    if not isinstance(body, dict):
        raise BadParameter("the drawing must be a JSON object")
    fields = Params([(str(key), str(v)) for key, v in body.items() if key in SKETCH_OPTIONS])
    plane = fields.choice("plane", tuple(PLANES)) or "xz"
    size = fields.number("size", low=0.01, high=10.0)
    k = fields.integer("k", default=10, low=1, high=MAX_K)
    parts = body.get("parts", False)
    if not isinstance(parts, bool):
        raise BadParameter("parts must be true or false")

    def work() -> dict[str, Any]:
        return views.sketch(
            service.store(),
            body.get("points"),
            body.get("times"),
            plane=plane,
            size=0.5 if size is None else size,
            parts=parts,
            k=k,
        )

    return JsonResponse(await _blocking(work))


#: The options of a drawing (besides its points, times and ``parts``).
SKETCH_OPTIONS = ("plane", "size", "k")


async def compose_page(request: Request) -> Response:
    return _shell(request.app.state.service, "compose.html")


async def clips_json(request: Request) -> Response:
    service: Service = request.app.state.service
    p = _params(request)
    limit = p.integer("limit", default=50, low=1, high=MAX_LIMIT)
    filters = ClipFilter(
        q=p.text("q", max_length=256),
        format=p.text("format", max_length=64),
        rate=p.number("rate", low=0.0),
        folder=p.text("folder", max_length=1024),
    )
    cursor = p.text("after", max_length=4096)
    after = None if cursor is None else name_of(cursor.encode("utf-8", "surrogateescape"))
    sort = p.choice("sort", SORTS) or "name"
    descending = p.choice("order", ("asc", "desc")) == "desc"

    def work() -> dict[str, Any]:
        store = service.store()
        cat = service.catalogue(store)
        return views.listing(
            store, cat, filters, after=after, limit=limit, sort=sort, descending=descending
        )

    return JsonResponse(await _blocking(work))


#: The routes under ``/clips/{key}/``: what follows the key -> the handler.
_CLIP_ROUTES: dict[bytes, str] = {
    b"/similar.json": "similar",
    b"/segments.json": "segments",
    b"/fig2.png": "fig2",
    b"/fig4.png": "fig4",
    b"/video.mp4": "video",
    b"/video/progress.json": "progress",
    b"/skeleton.json": "skeleton",
    b"/capture": "capture",
    **{b"/" + name.encode(): name for name in downloads.CLIP_FILES},
}


def _split_clip_path(raw: bytes) -> tuple[bytes, str]:
    """``/clips/KEY[SUFFIX]`` -> (KEY still percent-encoded, route)."""
    rest = raw[len(b"/clips/") :]
    key, slash, tail = rest.partition(b"/")
    suffix = slash + tail
    if suffix:
        route = _CLIP_ROUTES.get(suffix)
        if route is None:
            raise HTTPException(404)
        return key, route
    if key.endswith(b".json") and len(key) > 5:
        return key[:-5], "json"
    return key, "page"


async def clip_routes(request: Request) -> Response:
    service: Service = request.app.state.service
    key, route = _split_clip_path(_raw_path(request))
    p = _params(request)
    name = name_of(key)
    if route == "page":
        return await _clip_page(service, name)
    if route == "json":
        max_samples = p.integer("max_samples", default=2000, low=2, high=MAX_SAMPLES)
        return JsonResponse(await _blocking(_clip_json, service, name, max_samples))
    if route == "skeleton":
        max_frames = p.integer("max_frames", default=300, low=2, high=MAX_FRAMES)
        return JsonResponse(await _blocking(service.skeleton_json, name, max_frames))
    if route == "similar":
        k = p.integer("k", default=10, low=1, high=MAX_K)
        rerank = _rerank(p)
        return JsonResponse(
            await _blocking(lambda: views.similar(service.checked(name), name, k=k, rerank=rerank))
        )
    if route == "segments":
        start = p.required_number("start", low=0.0)
        end = p.required_number("end", low=0.0)
        if not start < end:
            raise BadParameter(f"start must be before end ({start:g} >= {end:g})")
        k = p.integer("k", default=10, low=1, high=MAX_K)
        rerank = _rerank(p)

        def segments() -> dict[str, Any]:
            store = service.checked(name)
            return views.segments(store, store.clip(name), start=start, end=end, k=k, rerank=rerank)

        return JsonResponse(await _blocking(segments))
    if route in downloads.CLIP_FILES or route == "capture":
        return await _clip_download(service, name, route)
    if route in ("fig2", "fig4"):
        range_header = request.headers.get("range")

        def draw() -> Path:
            store = service.checked(name)
            return media.figure(store, service.cache, store.clip(name), route)

        return file_response(await _blocking(draw), range_header, "image/png")

    def job() -> media.VideoJob:
        def make(store: Store) -> media.VideoJob:
            views.check_clip(store, name)
            return media.clip_video_job(store, store.clip(name), service.video)

        return service.video_job(("clip", name), make)

    if route == "progress":
        return await _progress(service, job)
    return await _video(request, service, job)


async def _clip_download(service: Service, name: str, route: str) -> Response:
    """A clip's capture file, samples or targets (``downloads.CLIP_FILES``) as a download."""
    if route == "capture":

        def capture() -> Path:
            store = service.checked(name)
            return downloads.capture_file(store, store.clip(name))

        path = await _blocking(capture)
        return FileResponse(
            path,
            media_type="application/octet-stream",
            headers={"Content-Disposition": disposition(path.name)},
        )
    what, fmt = downloads.CLIP_FILES[route]

    def clip_file() -> downloads.Download:
        store = service.checked(name)
        return downloads.clip_file(store.clip_data(name), what, fmt)

    return attachment(await _blocking(clip_file))


def _progress_json(service: Service, job: media.VideoJob) -> dict[str, Any]:
    status = service.cache.status(job.target(service.cache))
    return {
        "stage": status.stage,
        "frames_done": status.done,
        "frames_total": status.total,
        "waiters": status.waiters,
    }


async def _progress(service: Service, job: Callable[[], media.VideoJob]) -> Response:
    answer = await _blocking(lambda: _progress_json(service, job()))
    return JsonResponse(answer, headers={"Cache-Control": "no-store"})


async def _until_gone(request: Request) -> None:
    """Return when the client has closed the connection (``http.disconnect``)."""
    while True:
        message = await request.receive()
        if message["type"] == "http.disconnect":
            return


async def _video(
    request: Request, service: Service, job_of: Callable[[], media.VideoJob]
) -> Response:
    """Serve a video, rendering it first when missing. While it renders, this request counts
    as one waiting for it: when its client goes away, it stops waiting, and a render nobody
    waits for is cancelled (:meth:`RenderCache.leave`)."""
    import anyio

    job = await _blocking(job_of)
    cache = service.cache
    target = job.target(cache)
    range_header = request.headers.get("range")
    if target.is_file():
        return file_response(
            await _blocking(cache.get_tracked, job.kind, job.key, ".mp4", job.draw),
            range_header,
            "video/mp4",
        )
    ticket = cache.join(target)
    left = False
    outcome: list[Path | BaseException] = []

    async def watch() -> None:
        nonlocal left
        await _until_gone(request)
        if not outcome:
            left = True
            cache.leave(target, ticket, gone=True)

    async with anyio.create_task_group() as group:
        group.start_soon(watch)
        try:
            outcome.append(await _blocking(cache.get_tracked, job.kind, job.key, ".mp4", job.draw))
        except Exception as exc:  # raised again below, outside the task group
            outcome.append(exc)
        group.cancel_scope.cancel()
    if not left:
        cache.leave(target, ticket, gone=False)
    result = outcome[0]
    if isinstance(result, BaseException):
        raise result
    return file_response(result, range_header, "video/mp4")


def _clip_json(service: Service, name: str, max_samples: int) -> dict[str, Any]:
    store = service.checked(name)
    return views.clip_detail(store, store.clip_data(name), max_samples=max_samples)


async def _clip_page(service: Service, name: str) -> Response:
    def known() -> str | None:
        try:
            service.checked(name)
        except UnknownClipError as exc:
            return str(exc)
        return None

    missing = await _blocking(known)
    if missing is not None:
        body = (
            "<!doctype html><meta charset=utf-8><title>mdb: no such clip</title>"
            f"<h1>Not found</h1><p>{html.escape(missing)}</p><p><a href=/clips>All clips</a></p>"
        )
        return HTMLResponse(body, status_code=404)
    return _shell(service, "clip.html")


def _rerank(p: Params) -> str | None:
    """``rerank=``: ``dtw`` (the default, as ``mdb query``) or ``none``."""
    return None if p.choice("rerank", ("dtw", "none", "")) == "none" else "dtw"


def _items(p: Params) -> list[Item]:
    """The composition items of the query string, parsed from their text forms."""
    texts = p.all("item")
    if not MIN_ITEMS <= len(texts) <= MAX_ITEMS:
        raise BadParameter(f"give {MIN_ITEMS} to {MAX_ITEMS} items, not {len(texts)}")
    for text in texts:
        if not text or len(text) > 1024 or "\x00" in text:
            raise BadParameter("an item must be a clip name, NAME:START-END or like:NAME")
    return [parse_item(text) for text in texts]


def _compose(service: Service, items: list[Item]) -> tuple[Store, Any]:
    from mdb.compose import compose

    store = service.store()
    for item in items:
        views.check_item(store, item)
    return store, compose(store, items)


async def compose_json(request: Request) -> Response:
    service: Service = request.app.state.service
    items = _items(_params(request))

    def work() -> dict[str, Any]:
        return views.composition_json(_compose(service, items)[1])

    return JsonResponse(await _blocking(work))


def _composition_job(service: Service, items: list[Item]) -> Callable[[], media.VideoJob]:
    def job() -> media.VideoJob:
        def make(_: Store) -> media.VideoJob:
            store, comp = _compose(service, items)
            return media.composition_video_job(store, comp, service.video)

        return service.video_job(("composition", *items), make)

    return job


async def compose_check(request: Request) -> Response:
    service: Service = request.app.state.service
    p = _params(request)
    text = p.text("item", max_length=1024)
    if text is None:
        raise BadParameter("give the item to check: ?item=NAME, NAME:S-E or like:NAME")
    return JsonResponse(await _blocking(lambda: views.item_check(service.store(), text)))


async def compose_file(request: Request) -> Response:
    service: Service = request.app.state.service
    fmt = request.path_params["fmt"]
    if fmt not in downloads.COMPOSITION_FORMATS:
        raise HTTPException(404)
    items = _items(_params(request))

    def work() -> downloads.Download:
        return downloads.composition_file(_compose(service, items)[1], fmt)

    return attachment(await _blocking(work))


async def compose_video(request: Request) -> Response:
    service: Service = request.app.state.service
    return await _video(request, service, _composition_job(service, _items(_params(request))))


async def compose_progress(request: Request) -> Response:
    service: Service = request.app.state.service
    return await _progress(service, _composition_job(service, _items(_params(request))))


# ------------------------------------------------------------------------- errors


def _status(exc: MdbError) -> int:
    if isinstance(exc, UnknownClipError):
        return 404
    if isinstance(exc, RenderTooLong):
        return 413
    if isinstance(exc, Busy | RenderCancelled):
        return 503
    if isinstance(exc, InvalidInputError):
        return 400
    return 500


async def on_mdb_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, MdbError)
    status = _status(exc)
    message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if status == 500:
        log.error("%s: %s", request.url.path, message)
    headers = {"Retry-After": "5"} if status == 503 else {}
    return error(status, message, **headers)


async def on_http_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, HTTPException)
    messages = {404: "no such route", 405: "method not allowed"}
    return error(
        exc.status_code, messages.get(exc.status_code, str(exc.detail)), **(exc.headers or {})
    )


async def on_unexpected(request: Request, exc: Exception) -> Response:
    log.exception("unexpected error on %s", request.url.path)
    return error(500, "internal error")


# ---------------------------------------------------------------------- the app


def create_app(
    db: Path,
    *,
    cache_dir: Path | None = None,
    max_render_seconds: float = 60.0,
    video_size: tuple[int, int] = (640, 480),
    max_renders: int = 2,
    static_dir: Path | None = None,
    allowed_hosts: Sequence[str] = (),
    cache_limit: int | None = DEFAULT_CACHE_LIMIT,
) -> Starlette:
    """The web service over the database ``db`` (which must exist).

    Args:
        db: the database file.
        cache_dir: where rendered videos and figures are kept (default ``<db>.cache/``).
        max_render_seconds: longest clip or composition rendered; longer ones are 413.
        video_size: ``(width, height)`` of rendered videos, pixels (multiples of 8).
        max_renders: renders allowed at once; beyond them a request is 503.
        static_dir: the page's files (default: the packaged ``mdb/web/static``).
        allowed_hosts: names besides loopback that a request's ``Host`` may give (the
            ``--host`` it is served on); any other ``Host`` is 421 (:mod:`mdb.web.hosts`).
        cache_limit: bytes the cache folder may hold (least recently used files are
            removed first, after each render and once at start); ``None``: no bound.

    Raises:
        StoreError: ``db`` is missing or not an mdb database.
        InvalidInputError: a bad setting.
    """
    db = Path(db)
    width, height = video_size
    if width % 8 or height % 8 or not (16 <= width <= 3840 and 16 <= height <= 2160):
        raise InvalidInputError(
            f"video size must be multiples of 8 up to 3840x2160, not {video_size}"
        )
    if cache_limit is not None and cache_limit < 0:
        raise InvalidInputError(f"the cache limit must be >= 0 bytes, not {cache_limit}")
    if not max_render_seconds > 0 or max_renders < 1:
        raise InvalidInputError("max_render_seconds must be positive and max_renders at least 1")
    ready_for_reading(db)
    service = Service(
        db=db,
        cache=RenderCache(
            cache_dir or db.with_name(db.name + ".cache"),
            max_renders=max_renders,
            max_bytes=cache_limit,
        ),
        video=media.VideoSettings(
            width=width, height=height, max_seconds=float(max_render_seconds)
        ),
        static=Path(static_dir) if static_dir is not None else STATIC,
    )
    service.cache.trim()
    handlers: dict[Any, Callable[[Request, Exception], Awaitable[Response]]] = {
        MdbError: on_mdb_error,
        HTTPException: on_http_error,
        Exception: on_unexpected,
    }
    routes = [
        Route("/", home),
        Route("/clips", clips_page),
        Route("/clips.json", clips_json),
        Route("/clips/{rest:path}", clip_routes),
        Route("/sketch.json", sketch_json, methods=["POST"]),
        Route("/compose", compose_page),
        Route("/compose.json", compose_json),
        Route("/compose.{fmt}", compose_file),
        Route("/compose/check.json", compose_check),
        Route("/compose/video.mp4", compose_video),
        Route("/compose/video/progress.json", compose_progress),
        Mount("/static", StaticFiles(directory=service.static, check_dir=False), name="static"),
    ]
    guard = Middleware(HostCheck, names=allowed_names(allowed_hosts))
    app = Starlette(routes=routes, exception_handlers=handlers, middleware=[guard])
    app.state.service = service
    return app


__all__ = ["Service", "create_app"]
