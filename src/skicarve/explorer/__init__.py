"""The interactive explorer: skicarve in the browser, or inline in Jupyter.

``skicarve explore`` serves it on the loopback address (``http://127.0.0.1:5006``);
in a notebook, :func:`app` returns the same object, which displays inline::

    import panel as pn

    pn.extension(inline=True)  # JS and CSS from the installed wheels (offline)
    from skicarve.explorer import app

    app()

It needs the optional extra ``pip install 'skicarve[explorer]'`` (Panel, on Bokeh).
Panel is imported only here, lazily: the rest of skicarve never needs it.

Every number the page shows comes from the public API, the same calls a script makes
(:func:`skicarve.carved_turn`, :func:`skicarve.equilibrium`, :func:`skicarve.turn_sweep`,
:func:`skicarve.carving_diagram`); the explorer only chooses the inputs and draws.
"""

from __future__ import annotations

import importlib.util
import logging
import socket

import skicarve as sc

logger = logging.getLogger(__name__)

#: Default port of ``skicarve explore`` (Bokeh's and Panel's default).
DEFAULT_PORT = 5006
#: The explorer serves on the loopback interface only.
LOOPBACK = "127.0.0.1"

_MISSING = "the explorer needs the optional extra: pip install 'skicarve[explorer]' ({} is not installed)"


def available() -> bool:
    """Whether the explorer's extra (Panel) is installed."""
    return importlib.util.find_spec("panel") is not None


def _require_panel() -> None:
    for mod in ("panel", "bokeh", "param"):
        if importlib.util.find_spec(mod) is None:
            raise sc.InputError("explore", _MISSING.format(mod))


def app(**defaults):
    """The explorer as a Panel component (displays inline in Jupyter).

    Parameters
    ----------
    **defaults
        Starting inputs: ``ski`` (``"A"``, ``"B"``, ``"example"``), ``snow`` (a preset
        name), ``mass`` [kg], ``slope`` [deg], ``speed`` [m/s], ``traverse`` [deg],
        ``angulation`` [deg].

    Returns
    -------
    Explorer
        A :class:`panel.viewable.Viewer`; ``.servable()`` and ``pn.serve`` work on it too.
    """
    _require_panel()
    from ._app import Explorer

    return Explorer(**defaults)


def _check_port(port: int) -> int:
    if not isinstance(port, int) or not 1 <= port <= 65535:
        raise sc.InputError("--port", f"expected an integer in [1, 65535], got {port!r}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server does
        try:
            s.bind((LOOPBACK, port))
        except OSError:
            raise sc.InputError(
                "--port", f"{port} is in use on {LOOPBACK}; choose another with --port"
            ) from None
    return port


def serve(port: int = DEFAULT_PORT, *, open_browser: bool = True, ready=None) -> None:
    """Serve the explorer on ``http://127.0.0.1:port/`` until interrupted.

    Every JS and CSS file is served by this server from the installed Panel and Bokeh
    wheels (Bokeh's ``server`` resources), so the page works offline and no request
    leaves the machine.

    Parameters
    ----------
    port : int
        TCP port on the loopback address.
    open_browser : bool
        Open the page in the default browser.
    ready : callable(url), optional
        Called once the server listens (the CLI prints the address).

    Raises
    ------
    InputError
        The extra is not installed, or the port is invalid or in use.
    """
    _require_panel()
    port = _check_port(port)
    from ._app import serve_app

    serve_app(port, open_browser=open_browser, ready=ready)
