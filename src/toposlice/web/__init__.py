"""The topology selector: a local web page to see every interspace's alternatives and choose.

``toposlice select INPUT`` starts it. :class:`~toposlice.web.session.SelectorSession` holds the
state (numpy only); :mod:`toposlice.web.server` serves it over HTTP (Starlette and uvicorn,
the optional extra ``toposlice[select]``, imported only when serving). The page's built assets
are in ``static/`` (built from ``web/`` in the repository by ``make build``).
"""
