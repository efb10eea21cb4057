"""Serve a report of run folders on localhost until interrupted (`racingline view`)."""

from __future__ import annotations

import functools
import http.server
import shutil
import signal
import tempfile
import threading
import webbrowser
from collections.abc import Callable
from pathlib import Path

from ..errors import InputError
from .html import write_run_report


def serve_report(folders: list[str | Path], *, port: int = 0, open_browser: bool = True,
                 centre_line: bool = True, title: str = "",
                 ready: Callable[[str], None] = print) -> None:
    """Write the report of `folders` to a temporary folder and serve it on 127.0.0.1:`port`
    (0: any free port) until Ctrl-C, which raises KeyboardInterrupt; `ready` gets the URL
    once it serves. The temporary folder is removed either way."""
    tmp = Path(tempfile.mkdtemp(prefix="racingline-view-"))
    try:
        write_run_report(folders, tmp / "index.html", centre_line=centre_line, title=title)
        handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(tmp))
        try:
            server = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
        except OSError as err:
            raise InputError(f"--port {port}: cannot listen ({err.strerror})") from None
        url = f"http://127.0.0.1:{server.server_address[1]}/index.html"
        ready(url)
        if open_browser:
            threading.Timer(0.3, webbrowser.open, args=(url,)).start()
        # Ctrl-C (SIGINT) stops the server even where it was started with SIGINT ignored
        # (a shell's background job inherits SIG_IGN, and Python then never raises
        # KeyboardInterrupt)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            server.serve_forever()
        finally:
            server.server_close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
