"""The explorer's Panel app. Imported only through :mod:`skicarve.explorer`, which checks
that Panel is installed.

Layers: this module sits on top, beside the CLI. It calls only the public namespace
(``import skicarve as sc``), the same calls a script makes, and draws the results with
Bokeh. The single turn (or static load case) is computed in the event loop (about 3 ms
warm); the whole-turn sweep, the carving diagram and a layup upload run in background
threads with a progress bar, polled by a periodic callback, and a newer input cancels
the running job at its next progress report.

The parts: :mod:`skicarve.explorer._compute` (the inputs, the library calls, the
background jobs; no Panel), :mod:`skicarve.explorer._views` (the page: widgets, figures,
numbers and layout, built once and redrawn from each result), and this module (what
the page does: its inputs, the updates, the background jobs, the upload, the server).
"""

from __future__ import annotations

import html
import logging
import time
from pathlib import Path
from typing import Any

import panel as pn

import skicarve as sc

# the parts, also under their old names here
from ._compute import (
    SHEAR_KPA,
    SWEEP_ANGLES,
    YIELD_KPA,
    Inputs,
    _Job,
    compute,
    describe,
    pressure_image,
    read_ski_file,
)
from ._views import CUSTOM, _Views

logger = logging.getLogger(__name__)

#: Quiet time [s] after the last input change before a background job starts.
SWEEP_DELAY, DIAGRAM_DELAY = 0.25, 0.6
#: Period [ms] of the callback that polls the background jobs.
POLL_MS = 100
UPLOAD_PREFIX = "uploaded: "


def _kpa(field: str, value: float | None, span: tuple[float, float]) -> float | None:
    """An optional input in kPa, checked to lie in ``(lo, hi]``, in Pa (None when empty)."""
    if value is None:
        return None
    lo, hi = span
    if not (lo < value <= hi):  # NaN fails too
        raise sc.InputError(field, f"expected ({lo:g}, {hi:g}] kPa, got {value:g}")
    return value * 1e3


class Explorer(_Views, pn.viewable.Viewer):
    """The skicarve explorer: inputs in the sidebar, the library's results as numbers and views.

    Parameters
    ----------
    ski : {"A", "B", "example"}
    snow : str
        A preset of :data:`skicarve.SNOW_PRESETS`.
    mass, slope, speed, traverse, angulation : float
        Skier mass [kg], slope [deg], speed [m/s], traverse angle [deg], angulation [deg].
    """

    def __init__(
        self,
        ski: str = "A",
        snow: str = "medium",
        mass: float = 80.0,
        slope: float = 20.0,
        speed: float = 9.0,
        traverse: float = 90.0,
        angulation: float = 0.0,
        **params,
    ):
        super().__init__(**params)
        self._skis: dict[str, sc.Ski] = {}
        self._jobs: dict[str, _Job[Any]] = {}
        self._pending: dict[str, tuple[float, object, object]] = {}
        self._shown: dict[str, object] = {}
        self._done_html: dict[str, str] = {}
        self._inputs: Inputs | None = None
        self._busy = False
        self._poller = None
        self._build_widgets(ski, snow, mass, slope, speed, traverse, angulation)
        self._build_views()
        self._layout = self._build_layout()
        self._apply_preset()
        self.update()

    # ---------------------------------------------------------- input changes

    def _apply_preset(self):
        name = self.snow_select.value
        custom = name == CUSTOM
        self.k_input.disabled = self.py_input.disabled = self.ss_input.disabled = not custom
        if not custom:
            p = sc.SNOW_PRESETS[name]
            self._busy = True
            try:
                self.k_input.value = f"{p.k:g}"
                self.py_input.value = None if p.yield_pressure is None else p.yield_pressure / 1e3
                self.ss_input.value = None if p.shear_strength is None else p.shear_strength / 1e3
            finally:
                self._busy = False
        self.Mx.visible = self.static_by.value == "Mx"
        self.edging.visible = not self.Mx.visible

    def _snow_changed(self, event):
        self._apply_preset()
        self.update()

    def _changed(self, event):
        if not self._busy:
            self._apply_preset()
            self.update()

    def __panel__(self):
        if self._poller is None:
            self._poller = pn.state.add_periodic_callback(self._poll, period=POLL_MS)
        return self._layout

    # ----------------------------------------------------------------- inputs
    def _ski(self) -> sc.Ski:
        name = self.ski_select.value
        if name not in self._skis:
            self._skis[name] = sc.builtin_ski(name)
        return self._skis[name]

    def _snow(self) -> sc.SnowLaw:
        text = self.k_input.value.strip()
        try:
            k = float(text)
        except ValueError:
            raise sc.InputError(
                "k", f"expected the snow stiffness in N/m³ (e.g. 1.5e8), got {text!r}"
            ) from None
        py = _kpa("yield pressure", self.py_input.value, YIELD_KPA)
        # the lateral criterion's number: a preset's, or the custom snow's (empty: none)
        tau = _kpa("shear strength", self.ss_input.value, SHEAR_KPA)
        if self.law.value == "yielding":
            if py is None:
                raise sc.InputError("yield pressure", "the yielding law needs a yield pressure in kPa")
            return sc.YieldingSnow(k, py, tau)
        return sc.LinearSnow(k, py, tau)

    def inputs(self) -> Inputs:
        """The current inputs (raises :class:`skicarve.InputError` for a bad one)."""
        static = self.mode.active == 1
        by_angle = self.static_by.value == "edging angle"
        return Inputs(
            ski=self._ski(),
            snow=self._snow(),
            mass=self.mass.value,
            slope=self.slope.value,
            speed=self.speed.value,
            traverse=self.traverse.value,
            angulation=self.angulation.value,
            static=static,
            Fz=self.Fz.value,
            edging_angle=self.edging.value if by_angle else None,
            Mx=None if by_angle else self.Mx.value,
        )

    # ----------------------------------------------------------------- update
    def _show_message(self, text: str, kind: str = "error"):
        self.message.object = (
            f"<div class='sc-{kind}' data-q='message'>{html.escape(text)}</div>" if text else ""
        )

    def update(self):
        """Recompute the single turn (or static case) now; schedule the background jobs."""
        t0 = time.perf_counter()
        with pn.io.hold():  # one message to the browser for all the changes
            inp, t1 = self._update()
        t2 = time.perf_counter()
        if t1 is not None:
            self.timing.object = (
                f"<div style='color:#777;font-size:85%' data-q='timing'>computed in "
                f"{1e3 * (t1 - t0):.1f} ms, drawn and sent in {1e3 * (t2 - t1):.1f} ms"
                "</div>"
            )
        if inp is not None:
            if not inp.static:
                self._schedule("sweep", inp.sweep_key(), inp, SWEEP_DELAY)
            self._schedule("diagram", inp.diagram_key(), inp, DIAGRAM_DELAY)

    def _update(self):
        try:
            inp = self.inputs()
            res = compute(inp)
        except (sc.InputError, sc.NoCarvedTurnError) as exc:
            self._inputs = None
            self._show_message(str(exc))
            self._show_numbers(None)
            self._mark_current()
            return None, None
        except Exception as exc:
            logger.exception("explorer update failed")
            self._show_message(f"internal error: {type(exc).__name__}: {exc}")
            return None, None
        t1 = time.perf_counter()
        self._inputs = inp
        self._show_message("" if res.converged else f"not converged: {res.message}", "warn")
        self._show_numbers(res, inp)
        self._draw_equilibrium(res if inp.static else res.equilibrium)
        self._mark_current()
        return inp, t1

    def _mark_current(self):
        b, v = self.traverse.value, self.speed.value
        for s in self.beta_spans:
            s.location = b
        self.d_now.data = dict(v=[v], beta=[b])

    # -------------------------------------------------------- background jobs
    def _schedule(self, name: str, key, inp: Inputs, delay: float):
        if self._shown.get(name) == key:  # back to what is drawn: nothing to compute
            self._pending.pop(name, None)
            job = self._jobs.get(name)
            if job is not None and not job.done and job.key != key:
                job.cancel.set()
            else:
                self._status(name).object = self._done_html.get(name, "")
            return
        job = self._jobs.get(name)
        if job is not None and not job.done and job.key == key:
            return
        self._pending[name] = (time.perf_counter() + delay, key, inp)
        self._status(name).object = "<span style='color:#777'>waiting for the inputs to settle…</span>"

    def _status(self, name: str):
        return {"sweep": self.sweep_status, "diagram": self.diagram_status, "ski": self.upload_status}[name]

    def _start(self, name: str, key, inp: Inputs):
        old = self._jobs.get(name)
        if old is not None and not old.done:
            old.cancel.set()
        if name == "sweep":

            def fn(progress):
                return sc.turn_sweep(
                    inp.ski,
                    inp.snow,
                    mass=inp.mass,
                    speed=inp.speed,
                    slope_deg=inp.slope,
                    traverse_deg=SWEEP_ANGLES,
                    angulation_deg=inp.angulation,
                    progress=progress,
                )
        else:

            def fn(progress):
                return sc.carving_diagram(
                    inp.ski,
                    inp.snow,
                    mass=inp.mass,
                    slope_deg=inp.slope,
                    angulation_deg=inp.angulation,
                    progress=progress,
                )

        self._jobs[name] = _Job(name, key, fn, inp)

    def _poll(self):
        with pn.io.hold():
            self._poll_jobs()

    def _poll_jobs(self):
        now = time.perf_counter()
        for name, (due, key, inp) in list(self._pending.items()):
            if now >= due:
                del self._pending[name]
                self._start(name, key, inp)
        for name, job in list(self._jobs.items()):
            bar = {"sweep": self.sweep_progress, "diagram": self.diagram_progress, "ski": None}[name]
            status = self._status(name)
            if not job.done:
                i, n = job.progress
                if bar is not None:
                    bar.visible = True
                    bar.max = max(n, 1)
                    bar.value = i
                    status.object = f"<span style='color:#777'>{name}: {i}/{n or '…'}</span>"
                else:
                    status.object = "<span style='color:#777'>computing the ski from the file…</span>"
                continue
            del self._jobs[name]
            if bar is not None and name not in self._pending:
                bar.visible = False
            if job.cancel.is_set():
                if name not in self._pending:  # cancelled with nothing newer to do
                    status.object = self._done_html.get(name, "")
                continue
            if job.error is not None:
                status.object = f"<div class='sc-error' data-q='{name}-error'>{html.escape(job.error)}</div>"
                if name == "ski":
                    self._show_message(job.error)
                continue
            if name == "sweep":
                self._draw_sweep(job)
            elif name == "diagram":
                self._draw_diagram(job)
            else:
                self._add_uploaded(job)
            self._shown[name] = job.key

    # ----------------------------------------------------------------- upload
    def _uploaded(self, event):
        data, fname = self.upload.value, self.upload.filename or "uploaded.toml"
        if not data:
            return
        name = Path(fname).name

        def fn(progress):
            return read_ski_file(name, data)

        old = self._jobs.get("ski")
        if old is not None and not old.done:
            old.cancel.set()
        self._jobs["ski"] = _Job("ski", name, fn)
        self.upload_status.object = "<span style='color:#777'>reading the file…</span>"

    def _add_uploaded(self, job: _Job[sc.Ski]):
        ski = job.value()
        label = UPLOAD_PREFIX + ski.name
        self._skis[label] = ski
        opts = [o for o in self.ski_select.options if o != label] + [label]
        self.upload_status.object = (
            f"<span style='color:#060' data-q='upload-ok'>{html.escape(ski.name)}: "
            f"{ski.length:.2f} m, sidecut radius {ski.sidecut_radius:.1f} m</span>"
        )
        self._busy = True
        try:
            self.ski_select.options = opts
            self.ski_select.value = label
        finally:
            self._busy = False
        self.update()


def serve_app(port: int, *, open_browser: bool, ready=None) -> None:
    """Serve a new :class:`Explorer` per browser session on 127.0.0.1:port (blocking)."""
    from bokeh.settings import settings

    # JS and CSS from this server (the installed wheels), never from a CDN
    settings.resources.set_value("server")
    pn.extension(inline=True)
    t0 = time.perf_counter()
    Explorer()  # warm up: the first turn loads the compiled kernels
    logger.info("explorer warmed up in %.1f s", time.perf_counter() - t0)
    origins = [f"127.0.0.1:{port}", f"localhost:{port}"]
    server = pn.serve(
        {"/": lambda: Explorer().__panel__()},
        port=port,
        address="127.0.0.1",
        websocket_origin=origins,
        show=False,
        start=False,
        title="skicarve explorer",
        verbose=False,
    )
    server.start()
    url = f"http://127.0.0.1:{port}/"
    if ready is not None:
        ready(url)
    if open_browser:
        import webbrowser

        server.io_loop.add_callback(webbrowser.open, url)
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


__all__ = [
    "SWEEP_ANGLES",
    "Explorer",
    "Inputs",
    "compute",
    "describe",
    "pressure_image",
    "read_ski_file",
    "serve_app",
]
