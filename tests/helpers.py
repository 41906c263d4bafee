import numpy as np

import skicarve as sc


def straight_beam(*, length=1.6, half_width=0.035, EI=200.0, GJ=240.0, rho=20.0, n=9, x_mount=None):
    """A uniform, flat, straight beam (no sidecut, no camber)."""
    x_mount = length / 2 if x_mount is None else x_mount
    x = np.linspace(-x_mount, length - x_mount, n)
    one = np.ones(n)
    return sc.Ski(
        x=x,
        half_width=half_width * one,
        camber=0 * one,
        EI=EI * one,
        GJ=GJ * one,
        line_density=rho * one,
        name="beam",
    )


#: Chromium flags for headless runs as root in a container that keep it from calling home
#: (the browser tests of the explorer and of the paper report).
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
