"""What the explorer computes, without Panel or Bokeh: the inputs of the page
(:class:`Inputs`), the library calls on them (:func:`compute`, :func:`read_ski_file`),
the background jobs that run the slow ones (:class:`_Job`), and the pressure map
resampled for drawing (:func:`pressure_image`)."""

from __future__ import annotations

import functools
import logging
import math
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import numpy as np

import skicarve as sc

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

logger = logging.getLogger(__name__)

#: Traverse angles [deg] of the whole-turn sweep (0 to 180 by 5).
SWEEP_ANGLES = tuple(float(b) for b in range(0, 181, 5))
#: The custom snow's yield pressure and shear strength [kPa]: open below, closed above
#: (as ``--yield-pressure`` and ``--shear-strength``; the library's (0, 1e9] and
#: (0, 1e7] Pa).
YIELD_KPA = (0.0, 1e6)
SHEAR_KPA = (0.0, 1e4)


class _Cancelled(Exception):
    pass


_T = TypeVar("_T")


class _Job(Generic[_T]):
    """A library call ``fn(progress)`` in a background thread, with its progress and outcome."""

    def __init__(self, name: str, key, fn: Callable[[Callable[[int, int], None]], _T], inputs=None):
        self.name, self.key, self.inputs = name, key, inputs
        self.cancel = threading.Event()
        self.progress = (0, 0)
        self.result: _T | None = None
        self.error: str | None = None
        self.done = False
        self.seconds = 0.0
        self._t0 = time.perf_counter()
        self.thread = threading.Thread(
            target=self._run, args=(fn,), daemon=True, name=f"skicarve-explorer-{name}"
        )
        self.thread.start()

    def report(self, i: int, n: int) -> None:
        """The library's ``progress`` callback; raises to cancel an outdated job."""
        self.progress = (i, n)
        if self.cancel.is_set():
            raise _Cancelled

    def _run(self, fn):
        try:
            self.result = fn(self.report)
        except _Cancelled:
            pass
        except (sc.InputError, sc.NoCarvedTurnError) as exc:
            self.error = str(exc)
        except Exception as exc:  # a bug: keep the page alive and say so
            logger.exception("explorer job %s failed", self.name)
            self.error = f"internal error: {type(exc).__name__}: {exc}"
        finally:
            self.seconds = time.perf_counter() - self._t0
            self.done = True

    def value(self) -> _T:
        """The result of a job that is done without an error."""
        if self.result is None:
            raise RuntimeError(f"the explorer job {self.name!r} has no result ({self.error or 'not done'})")
        return self.result


@dataclass(frozen=True)
class Inputs:
    """One snapshot of the page's inputs (SI units, angles in degrees)."""

    ski: sc.Ski
    snow: sc.SnowLaw
    mass: float
    slope: float
    speed: float
    traverse: float
    angulation: float
    static: bool
    Fz: float
    edging_angle: float | None
    Mx: float | None

    def snow_key(self):
        return (type(self.snow).__name__, self.snow.k, self.snow.yield_pressure, self.snow.shear_strength)

    def sweep_key(self):
        return (id(self.ski), self.snow_key(), self.mass, self.slope, self.speed, self.angulation)

    def diagram_key(self):
        return (id(self.ski), self.snow_key(), self.mass, self.slope, self.angulation)


def compute(inp: Inputs):
    """The displayed result: ``sc.carved_turn`` (turn tab) or ``sc.equilibrium`` (static tab)."""
    if inp.static:
        return sc.equilibrium(inp.ski, inp.snow, Fz=inp.Fz, Mx=inp.Mx, edging_angle_deg=inp.edging_angle)
    return sc.carved_turn(
        inp.ski,
        inp.snow,
        mass=inp.mass,
        speed=inp.speed,
        slope_deg=inp.slope,
        traverse_deg=inp.traverse,
        angulation_deg=inp.angulation,
    )


def describe(inp: Inputs) -> str:
    """The case the numbers belong to, in one line (shown above them)."""
    snow = inp.snow
    law = "" if isinstance(snow, sc.LinearSnow) else f" {type(snow).__name__}"
    txt = f"{inp.ski.name} · snow{law} k = {snow.k:.3g} N/m³"
    if snow.yield_pressure is not None:
        txt += f", p_y = {snow.yield_pressure / 1e3:.0f} kPa"
    if snow.shear_strength is not None:
        txt += f", S_f = {snow.shear_strength / 1e3:.0f} kPa"
    if inp.static:
        load = f"φ₀ = {inp.edging_angle:.1f}°" if inp.edging_angle is not None else f"Mx = {inp.Mx:.0f} N m"
        return txt + f" · static: Fz = {inp.Fz:.0f} N, {load}"
    txt += f" · {inp.mass:.0f} kg · slope {inp.slope:.1f}° · {inp.speed:.1f} m/s · β {inp.traverse:.0f}°"
    return txt + (f" · angulation {inp.angulation:.1f}°" if inp.angulation else "")


def _fmt(v, fmt: str, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:{fmt}}" + (f" {unit}" if unit else "")


@functools.lru_cache(maxsize=8)
def _image_grid(x_bytes: bytes, w_bytes: bytes, neta: int, nx: int, ny: int):
    """Interpolation weights of :func:`pressure_image`; they depend on the ski only."""
    x, w = np.frombuffer(x_bytes), np.frombuffer(w_bytes)
    xu = np.linspace(x[0], x[-1], nx)
    wu = np.interp(xu, x, w)
    ix = np.clip(np.searchsorted(x, xu) - 1, 0, x.size - 2)
    fx = ((xu - x[ix]) / (x[ix + 1] - x[ix]))[:, None]
    wmax = float(w.max())
    yu = np.linspace(-wmax, wmax, ny)
    eta = yu[None, :] / wu[:, None]
    s = (eta + 1.0) * 0.5 * (neta - 1)
    j = np.clip(np.floor(s).astype(int), 0, neta - 2)
    flat = (np.arange(nx)[:, None] * neta + j).ravel()  # index into pu.ravel()
    return xu, yu, ix, fx, flat, (s - j).ravel(), (np.abs(eta) > 1.0).ravel()


def pressure_image(eq, nx: int = 301, ny: int = 161):
    """The pressure field p(x, y) resampled on a regular grid over x and the width.

    Returns (x, y, image [kPa], shape (ny, nx)); NaN outside the ski's outline and
    where the ski does not touch the snow.
    The library gives p on ``y = eta w(x)`` with eta uniform in [-1, 1]; this
    interpolates linearly in x and eta.
    """
    p = eq.pressure
    xu, yu, ix, fx, flat, fj, outside = _image_grid(
        np.ascontiguousarray(eq.x, float).tobytes(),
        np.ascontiguousarray(eq.half_width, float).tobytes(),
        p.shape[1],
        nx,
        ny,
    )
    pu = (p[ix] * (1 - fx) + p[ix + 1] * fx).ravel()  # p on the regular x, per eta column
    img = pu[flat] * (1 - fj) + pu[flat + 1] * fj
    img[outside | (img <= 0.0)] = np.nan  # outside the ski, or no contact
    return xu, yu, img.reshape(nx, ny).T / 1e3


def _kasa_circle(x, y):
    """Algebraic least-squares circle (centre, radius) through points, for drawing."""
    x0, y0 = x.mean(), y.mean()
    u, v = x - x0, y - y0
    A = np.column_stack([u, v, np.ones_like(u)])
    sol, *_ = np.linalg.lstsq(A, u**2 + v**2, rcond=None)
    uc, vc = sol[0] / 2, sol[1] / 2
    return x0 + uc, y0 + vc, math.sqrt(max(sol[2] + uc**2 + vc**2, 0.0))


def read_ski_file(filename: str, data: bytes) -> sc.Ski:
    """A ski from the bytes of an uploaded ski TOML file or layup TOML file.

    A file with ``[[layers]]`` is a layup (``sc.load_layup`` and ``sc.layup_to_ski``),
    anything else a ski file (``sc.load_ski``). The library's messages name the file
    by its name, not by the temporary folder it is read from.
    """
    with tempfile.TemporaryDirectory(prefix="skicarve-upload-") as tmp:
        path = Path(tmp) / (Path(filename).name or "uploaded.toml")
        path.write_bytes(data)
        try:
            try:
                doc = tomllib.loads(data.decode("utf-8"))
            except (tomllib.TOMLDecodeError, UnicodeDecodeError):
                doc = None  # the library says what is wrong
            if isinstance(doc, dict) and "layers" in doc:
                ski, _ = sc.layup_to_ski(sc.load_layup(path))
                return ski
            return sc.load_ski(path)
        except sc.InputError as exc:
            text = str(exc).replace(str(path), path.name).replace(tmp + "/", "")
            raise sc.InputError(exc.field, text.removeprefix(f"{exc.field}: ")) from None
