"""``skicarve explore``: the interactive explorer in the browser (skicarve[explorer])."""

from __future__ import annotations

from ._common import integer, stderr_line


def register(sub) -> None:
    ex = sub.add_parser("explore", help="interactive explorer in the browser (needs skicarve[explorer])")
    ex.add_argument(
        "--port", type=integer, default=5006, help="port on 127.0.0.1, 1 to 65535 (default %(default)s)"
    )
    ex.add_argument("--no-browser", action="store_true", help="do not open a browser")
    ex.set_defaults(func=cmd_explore, flags={"port": "--port"})


def cmd_explore(args) -> int:
    from ..explorer import serve

    try:
        serve(
            args.port,
            open_browser=not args.no_browser,
            ready=lambda url: print(f"skicarve explorer: {url} (Ctrl+C to stop)", flush=True),
        )
    except KeyboardInterrupt:  # Ctrl+C is how the server is stopped: a normal end
        stderr_line("skicarve explorer: stopped")
    return 0
