"""``mdb serve``: a local, read-only web service over one database, and its page.

The service (:func:`mdb.web.app.create_app`, Starlette) answers the clip list with facets,
one clip with its targets and samples, similar clips and segments, the paper's figures, and
playback videos rendered by the sensory-motor model; ``static/`` holds the browser page.
See docs/web.md. Only ``mdb serve`` (and the tests) import this package, so the CLI's
``--help`` never loads Starlette.
"""
