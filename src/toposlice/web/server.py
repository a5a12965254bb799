"""The selector's HTTP server: the page, its assets and a small JSON API over a
:class:`~toposlice.web.session.SelectorSession`.

Security (a local tool that can write a file):

- it binds 127.0.0.1 only;
- every request needs the launch token (``secrets.token_urlsafe``), given once in the page's
  address (``/?token=...``, which sets a ``SameSite=Strict``, ``HttpOnly`` cookie and redirects to
  ``/`` so that the token leaves the address bar), then as that cookie, or as
  ``Authorization: Bearer TOKEN``; compared in constant time (``secrets.compare_digest``); any
  request without it gets 403;
- a ``Host`` header other than ``127.0.0.1`` or ``localhost`` (at the server's port) gets 403:
  a page of another site that rebinds its DNS name to 127.0.0.1 cannot talk to it;
- no path or file name from a request is ever opened: the assets are a fixed table read at
  start, and ``POST /api/save`` writes the file fixed at launch;
- every response carries a strict Content-Security-Policy (scripts, styles and connections to
  this origin only, no inline script, no framing).

API (JSON unless noted; ranks are 0-based):

=======================================================  =======================================
``GET /api/stack``                                       slices and interspaces
``GET /api/interspaces/{i}/candidates?k=&singularities=`` the ranked candidates
``PUT /api/choices/{i}``  ``{"rank": r[, "singularities": s]}``  choose; returns the state
``GET /api/state``                                       choices, components, genus, volume, version
``GET /api/mesh?kind=smoothed|initial``                  binary mesh (:func:`~toposlice.web.session.encode_mesh`)
``GET /api/topologies?k=``                               the k best whole-stack topologies
``POST /api/topologies/{j}``                             apply one of them
``POST /api/constrain``  ``{"components", "genus"}``     best topology under them (422 if impossible)
``POST /api/save``                                       write the topology file fixed at launch
=======================================================  =======================================
"""

from __future__ import annotations

import json
import pathlib
import secrets

from ..errors import InfeasibleConstraintError, MissingDependencyError, ToposliceError

__all__ = ["create_app", "serve", "static_files", "CSP", "COOKIE", "STATIC"]

#: Where ``vite build`` puts the page (``make build``).
STATIC = pathlib.Path(__file__).resolve().parent / "static"

#: The cookie that carries the token after the first page load.
COOKIE = "toposlice_token"

CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
       "connect-src 'self'; font-src 'self'; worker-src 'self' blob:; base-uri 'none'; form-action 'none'; "
       "frame-ancestors 'none'")

_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".svg": "image/svg+xml", ".png": "image/png",
          ".json": "application/json", ".map": "application/json", ".ico": "image/x-icon",
          ".woff2": "font/woff2", ".txt": "text/plain; charset=utf-8"}

_HEADERS = {"content-security-policy": CSP, "x-content-type-options": "nosniff", "referrer-policy": "no-referrer",
            "x-frame-options": "DENY", "cross-origin-opener-policy": "same-origin",
            "cross-origin-resource-policy": "same-origin"}


def static_files(root=STATIC) -> dict:
    """The page's files as ``{url path: (bytes, content type)}``, read once; an empty dict
    when the page was not built."""
    root = pathlib.Path(root)
    out = {}
    if not root.is_dir():
        return out
    for p in sorted(root.rglob("*")):
        if p.is_file():
            rel = p.relative_to(root).as_posix()
            out["/" + rel] = (p.read_bytes(), _TYPES.get(p.suffix.lower(), "application/octet-stream"))
    return out


def _require_server():
    try:
        import starlette  # noqa: F401
    except ImportError:
        raise MissingDependencyError("the selector needs starlette and uvicorn: pip install 'toposlice[select]'") from None


def create_app(session, token: str, *, port: int | None = None, static=None):
    """The ASGI application of ``session``, guarded by ``token``.

    Parameters
    ----------
    session : SelectorSession
    token : str
        The secret every request must carry.
    port : int, optional
        The server's port: a ``Host`` header naming another port is refused too.
    static : dict, optional
        The page's files (default :func:`static_files`).
    """
    _require_server()
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import JSONResponse, RedirectResponse, Response
    from starlette.routing import Route

    files = static_files() if static is None else static
    secret = token.encode()

    def valid(given) -> bool:
        return isinstance(given, str) and secrets.compare_digest(given.encode(), secret)

    def host_allowed(request) -> bool:
        host = request.headers.get("host", "")
        name, _, p = host.rpartition(":") if host.count(":") == 1 else (host, "", "")
        if not name:
            name, p = host, ""
        if name not in ("127.0.0.1", "localhost"):
            return False
        return port is None or p == "" or p == str(port)

    def error(status: int, message: str):
        return JSONResponse({"error": message}, status_code=status)

    async def guard(scope, receive, send, app):
        request = Request(scope)
        if not host_allowed(request):
            resp = error(403, "forbidden: this server answers to 127.0.0.1 and localhost only")
        else:
            auth = request.headers.get("authorization", "")
            bearer = auth[7:] if auth.lower().startswith("bearer ") else None
            query = request.query_params.get("token") if scope["path"] == "/" else None
            if valid(query):  # the first load: keep the token in a cookie, drop it from the address
                resp = RedirectResponse("/", status_code=303)
                resp.set_cookie(COOKIE, token, httponly=True, samesite="strict", path="/")
            elif valid(bearer) or valid(request.cookies.get(COOKIE)):
                resp = None
            else:
                resp = error(403, "forbidden: a valid token is required (open the address toposlice select printed)")
        if resp is not None:
            await _with_headers(resp)(scope, receive, send)
            return
        await app(scope, receive, _secure_send(send))

    def page(request):
        name = request.url.path
        if name == "/":
            name = "/index.html"
        hit = files.get(name)
        if hit is None:
            if name == "/index.html":
                return Response("<!doctype html><title>toposlice</title><p>The selector's page was not built "
                                "(run <code>make build</code>); the API works.</p>",
                                media_type="text/html", status_code=503)
            return error(404, "not found")
        headers = {"cache-control": "no-cache" if name.endswith(".html") else "max-age=3600"}
        return Response(hit[0], media_type=hit[1], headers=headers)

    async def read_body(request) -> dict:
        raw = await request.body()
        if len(raw) > 1 << 16:
            raise _BadRequest("request body too large")
        try:
            doc = json.loads(raw or b"{}")
        except (ValueError, UnicodeDecodeError):
            raise _BadRequest("the body must be JSON") from None
        if not isinstance(doc, dict):
            raise _BadRequest("the body must be a JSON object")
        return doc

    def run(fn, *, with_body=False):
        """A JSON endpoint, its work on a worker thread: ToposliceError → 400 (422 for an
        impossible constraint, 404 for a missing interspace), never a traceback."""
        import anyio.to_thread

        async def endpoint(request):
            try:
                doc = await read_body(request) if with_body else None
                out = await anyio.to_thread.run_sync(lambda: fn(request, doc) if with_body else fn(request))
            except InfeasibleConstraintError as e:
                return error(422, str(e))
            except IndexError as e:  # OutOfRangeError
                return error(404 if "does not exist" in str(e) else 400, str(e))
            except (ToposliceError, _BadRequest) as e:
                return error(400, str(e))
            if isinstance(out, Response):
                return out
            return JSONResponse(_finite(out), headers={"cache-control": "no-store"})
        return endpoint

    def int_param(request, name, default=None, *, source=None):
        v = (source if source is not None else request.query_params).get(name, default)
        if v is None or v == "":
            return default
        if isinstance(v, bool):
            raise _BadRequest(f"{name} must be an integer, got {v!r}")
        try:
            return int(v)
        except (TypeError, ValueError):
            raise _BadRequest(f"{name} must be an integer, got {v!r}") from None

    def path_int(request, name):
        try:
            return int(request.path_params[name])
        except ValueError:
            raise _BadRequest(f"{name} must be an integer") from None

    def api_stack(request):
        return session.overview()

    def api_candidates(request):
        return session.candidates(path_int(request, "i"), int_param(request, "k", 20),
                                  int_param(request, "singularities"))

    def api_choose(request, doc):
        if "rank" not in doc:
            raise _BadRequest('the body must be {"rank": r} (0-based), optionally with "singularities"')
        rank = doc["rank"]
        if isinstance(rank, bool) or not isinstance(rank, int):
            raise _BadRequest(f"rank must be an integer, got {rank!r}")
        s = doc.get("singularities")
        if s is not None and (isinstance(s, bool) or not isinstance(s, int)):
            raise _BadRequest(f"singularities must be an integer or null, got {s!r}")
        return session.choose(path_int(request, "i"), rank, s)

    def api_state(request):
        return session.state()

    def api_mesh(request):
        from .session import encode_mesh

        v, f, version = session.mesh(request.query_params.get("kind", "smoothed"))
        return Response(encode_mesh(v, f, version), media_type="application/octet-stream",
                        headers={"cache-control": "no-store", "x-toposlice-version": str(version)})

    def api_topologies(request):
        return {"topologies": session.topologies(int_param(request, "k", 5))}

    def api_apply(request):
        return session.apply_whole(path_int(request, "j"))

    def api_constrain(request, doc):
        vals = {}
        for name in ("components", "genus"):
            v = doc.get(name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
                raise _BadRequest(f"{name} must be an integer or null, got {v!r}")
            vals[name] = v
        return session.constrain(vals["components"], vals["genus"])

    def api_save(request):
        return {"path": session.save(), "version": session.version}

    routes = [
        Route("/api/stack", run(api_stack), methods=["GET"]),
        Route("/api/interspaces/{i}/candidates", run(api_candidates), methods=["GET"]),
        Route("/api/choices/{i}", run(api_choose, with_body=True), methods=["PUT"]),
        Route("/api/state", run(api_state), methods=["GET"]),
        Route("/api/mesh", run(api_mesh), methods=["GET"]),
        Route("/api/topologies", run(api_topologies), methods=["GET"]),
        Route("/api/topologies/{j}", run(api_apply), methods=["POST"]),
        Route("/api/constrain", run(api_constrain, with_body=True), methods=["POST"]),
        Route("/api/save", run(api_save), methods=["POST"]),
    ]
    routes += [Route(path, page, methods=["GET"]) for path in sorted(set(files) | {"/", "/index.html"})]
    inner = Starlette(routes=routes)

    async def app(scope, receive, send):
        if scope["type"] == "http":
            await guard(scope, receive, send, inner)
        else:
            await inner(scope, receive, send)

    return app


def _finite(x):
    """``x`` with non-finite floats as None (JSON has no infinity)."""
    if isinstance(x, float):
        return x if x == x and abs(x) != float("inf") else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


class _BadRequest(Exception):
    """A request the API cannot take (400 with the message)."""


def _with_headers(resp):
    for k, v in _HEADERS.items():
        resp.headers[k] = v
    return resp


def _secure_send(send):
    async def wrapped(message):
        if message["type"] == "http.response.start":
            headers = [(k, v) for k, v in message.get("headers", []) if k.decode().lower() not in _HEADERS]
            headers += [(k.encode(), v.encode()) for k, v in _HEADERS.items()]
            message = dict(message, headers=headers)
        await send(message)
    return wrapped


def serve(session, *, port: int = 0, open_browser: bool = True, token: str | None = None, announce=print,
          ready=None) -> int:
    """Serve ``session`` on 127.0.0.1 until interrupted; returns 0.

    Prints ``toposlice selector: http://127.0.0.1:PORT/?token=TOKEN`` first (through
    ``announce``), then opens that address in the default browser unless ``open_browser`` is
    False. ``port=0`` takes a free port. ``ready(server)`` is called once it listens (tests stop
    it with ``server.should_exit = True``).
    """
    _require_server()
    import socket

    import uvicorn

    token = token or secrets.token_urlsafe(32)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        sock.bind(("127.0.0.1", int(port)))
    except OSError as e:
        sock.close()
        raise ToposliceError(f"cannot listen on 127.0.0.1:{port}: {e.strerror or e}") from None
    sock.listen(64)
    real = sock.getsockname()[1]
    url = f"http://127.0.0.1:{real}/?token={token}"
    app = create_app(session, token, port=real)
    config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")
    server = uvicorn.Server(config)
    announce(f"toposlice selector: {url}")
    if open_browser:
        import webbrowser

        webbrowser.open(url)
    if ready is not None:
        import threading

        def notify():
            import time

            while not server.started and not server.should_exit:
                time.sleep(0.01)
            ready(server)
        threading.Thread(target=notify, daemon=True).start()
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:  # Ctrl-C is how the selector ends (uvicorn re-raises it after shutting down)
        pass
    finally:
        sock.close()
    return 0
