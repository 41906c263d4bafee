"""The explorer's page: the widgets, the Bokeh figures, the numbers table and the layout
of :class:`Explorer <skicarve.explorer._app.Explorer>`, built once and redrawn from each
result."""

from __future__ import annotations

import html

import numpy as np
import panel as pn
from bokeh.core.property.validation import without_property_validation
from bokeh.models import ColumnDataSource, LinearColorMapper

# from its submodule: bokeh.models builds its __all__ at run time, which mypy cannot read
from bokeh.models.annotations import ColorBar, Span
from bokeh.palettes import Turbo256
from bokeh.plotting import figure
from bokeh.plotting.contour import contour_data

import skicarve as sc

from ._compute import (
    SHEAR_KPA,
    SWEEP_ANGLES,
    YIELD_KPA,
    Inputs,
    _fmt,
    _Job,
    _kasa_circle,
    describe,
    pressure_image,
)

CUSTOM = "custom (k, p_y and S_f below)"

_CSS = """
.sc-table td { padding: 1px 8px; } .sc-table td:first-child { color: #555; }
.sc-case { color: #555; font-size: 90%; margin-bottom: 4px; }
.sc-value { font-weight: 600; font-variant-numeric: tabular-nums; }
.sc-error { color: #a00; background: #fee; border: 1px solid #d99; padding: 6px 10px;
            border-radius: 4px; font-family: monospace; }
.sc-warn { color: #840; background: #ffe; border: 1px solid #dc8; padding: 6px 10px; border-radius: 4px; }
.sc-verdict-carves { color: #060; font-weight: 600; } .sc-verdict-skids { color: #a00; font-weight: 600; }
"""


def _fig(title, x_label, y_label, height=230, **kw):
    f = figure(
        title=title,
        height=height,
        sizing_mode="stretch_width",
        tools="pan,wheel_zoom,box_zoom,reset,save",
        toolbar_location="right",
        **kw,
    )
    f.xaxis.axis_label, f.yaxis.axis_label = x_label, y_label
    f.toolbar.logo = None
    return f


class _Views:
    """The page of the :class:`Explorer <skicarve.explorer._app.Explorer>`: its widgets,
    figures, numbers and layout (a mixin: what the page does on a change is the
    Explorer's, its callbacks are the Explorer's methods)."""

    _done_html: dict[str, str]  # the last finished job's status line, per job

    def _build_widgets(self, ski, snow, mass, slope, speed, traverse, angulation):
        W = pn.widgets
        self.ski_select = W.Select(
            label="Ski", options=list(sc.BUILTIN_SKIS), value=ski, width=280, css_classes=["sc-ski"]
        )
        self.upload = W.FileInput(accept=".toml", multiple=False, width=280)
        self.upload_status = pn.pane.HTML("", width=280, css_classes=["sc-upload-status"])
        self.snow_select = W.Select(
            label="Snow", options=[*sc.SNOW_PRESETS, CUSTOM], value=snow, width=280, css_classes=["sc-snow"]
        )
        self.law = W.RadioButtonGroup(
            label="Snow law", options=["linear", "yielding"], value="linear", width=280
        )
        self.k_input = W.TextInput(label="Snow stiffness k [N/m³]", value="", width=135)
        self.py_input = W.FloatInput(
            label="Yield pressure p_y [kPa]", value=None, start=0.0, end=YIELD_KPA[1], step=10.0, width=135
        )
        # the lateral criterion's number (the verdict's shear margin); empty: not checked
        self.ss_input = W.FloatInput(
            label="Shear strength S_f [kPa]",
            value=None,
            start=0.0,
            end=SHEAR_KPA[1],
            step=10.0,
            width=135,
            css_classes=["sc-shear-strength"],
        )

        def slider(key, name, lo, hi, step, value, fmt="0.0"):
            return W.EditableFloatSlider(
                label=name,
                start=lo,
                end=hi,
                step=step,
                value=float(value),
                fixed_start=lo,
                fixed_end=hi,
                format=fmt,
                width=280,
                css_classes=[f"sc-{key}"],
            )

        self.mass = slider("mass", "Skier mass [kg]", 20.0, 200.0, 1.0, mass, "0")
        self.slope = slider("slope", "Slope α [°]", 0.0, 60.0, 0.5, slope)
        self.speed = slider("speed", "Speed v [m/s]", 0.5, 40.0, 0.1, speed)
        self.traverse = slider("traverse", "Traverse angle β [°]", 0.0, 180.0, 1.0, traverse, "0")
        self.angulation = slider("angulation", "Angulation [°]", 0.0, 40.0, 0.5, angulation)
        self.Fz = slider("Fz", "Normal force Fz [N]", 0.0, 5000.0, 10.0, 1200.0, "0")
        self.static_by = W.RadioButtonGroup(
            label="Edging given by", options=["edging angle", "Mx"], value="edging angle", width=280
        )
        self.edging = slider("edging", "Edging angle φ₀ [°]", -85.0, 85.0, 0.5, 50.0)
        self.Mx = slider("Mx", "Edging moment Mx [N m]", -400.0, 400.0, 1.0, 100.0, "0")
        self.turn_box = pn.Column(
            self.mass, self.slope, self.speed, self.traverse, self.angulation, name="Carved turn"
        )
        self.static_box = pn.Column(self.Fz, self.static_by, self.edging, self.Mx, name="Static load")
        self.mode = pn.Tabs(self.turn_box, self.static_box, width=300)
        for w in (
            self.ski_select,
            self.law,
            self.k_input,
            self.py_input,
            self.ss_input,
            self.mass,
            self.slope,
            self.speed,
            self.traverse,
            self.angulation,
            self.Fz,
            self.static_by,
            self.edging,
            self.Mx,
        ):
            w.param.watch(self._changed, "value")
        self.snow_select.param.watch(self._snow_changed, "value")
        self.mode.param.watch(self._changed, "active")
        self.upload.param.watch(self._uploaded, "value")

    def _build_layout(self):
        side = pn.Column(
            pn.pane.HTML(
                "<h2 style='margin:4px 0'>skicarve explorer</h2>"
                "<div style='color:#555;font-size:90%'>Kaps, Mössner, Nachbauer &amp; Stenberg "
                "(2001): the pressure under a ski in a carved turn</div>",
                width=290,
            ),
            self.ski_select,
            pn.pane.HTML(
                "<div style='font-size:85%;color:#555'>or upload a ski or layup file (.toml)</div>", width=280
            ),
            self.upload,
            self.upload_status,
            self.snow_select,
            self.law,
            pn.Row(self.k_input, self.py_input),
            self.ss_input,
            self.mode,
            width=310,
        )
        main = pn.Column(
            self.message,
            pn.Row(self.numbers, pn.Column(self.timing)),
            self.fig_pressure,
            pn.Row(self.fig_h, self.fig_phi, sizing_mode="stretch_width"),
            self.fig_edge,
            pn.Row(
                pn.Column(
                    pn.Row(self.sweep_progress, self.sweep_status),
                    self.fig_sw_r,
                    self.fig_sw_p,
                    sizing_mode="stretch_width",
                ),
                pn.Column(
                    pn.Row(self.diagram_progress, self.diagram_status),
                    self.fig_diagram,
                    sizing_mode="stretch_width",
                ),
                sizing_mode="stretch_width",
            ),
            sizing_mode="stretch_width",
        )
        return pn.Row(side, main, sizing_mode="stretch_width", stylesheets=[_CSS])

    def _build_views(self):
        """The panes and figures, empty until the first result is drawn."""
        self.message = pn.pane.HTML("", sizing_mode="stretch_width", css_classes=["sc-message"])
        self.numbers = pn.pane.HTML("", width=560, css_classes=["sc-numbers"])
        self.timing = pn.pane.HTML("", css_classes=["sc-timing"])
        self._build_ski_figures()
        self._build_turn_figures()
        self._build_diagram_figure()

    def _build_ski_figures(self):
        """The equilibrium: the pressure map, h(x) and φ(x), the loaded edge."""
        # pressure heat map over x and the width
        self.p_mapper = LinearColorMapper(palette=Turbo256, low=0, high=1, nan_color=(0, 0, 0, 0))
        f = _fig(
            "Pressure under the ski (grey: no contact)",
            "x along the ski [m] (tail < 0 < shovel)",
            "across the width [mm]",
            height=250,
        )
        self.p_src = ColumnDataSource(dict(image=[np.zeros((2, 2))], x=[0.0], y=[0.0], dw=[1.0], dh=[1.0]))
        self.outline_src = ColumnDataSource(dict(x=[], top=[], bottom=[]))
        f.varea("x", "bottom", "top", source=self.outline_src, fill_color="#e8e8e8")
        f.image(image="image", x="x", y="y", dw="dw", dh="dh", color_mapper=self.p_mapper, source=self.p_src)
        f.line("x", "top", source=self.outline_src, color="black", line_width=1)
        f.line("x", "bottom", source=self.outline_src, color="black", line_width=1)
        f.add_layout(ColorBar(color_mapper=self.p_mapper, title="p [kPa]", width=12), "right")
        self.fig_pressure = f

        self.h_src = ColumnDataSource(dict(x=[], h=[], phi=[]))
        fh = _fig("Deflection h(x)", "x [m]", "h [mm]", height=210)
        fh.line("x", "h", source=self.h_src, line_width=2, color="#1f77b4")
        fp = _fig("Twist φ(x)", "x [m]", "φ [°]", height=210, x_range=fh.x_range)
        fp.line("x", "phi", source=self.h_src, line_width=2, color="#d62728")
        self.fig_h, self.fig_phi = fh, fp

        self.edge_src = ColumnDataSource(dict(x=[], Y=[]))
        self.edge_c_src = ColumnDataSource(dict(x=[], Y=[]))
        self.circle_src = ColumnDataSource(dict(x=[], Y=[]))
        fe = _fig("Loaded edge projected on the snow", "x [m]", "lateral position Y [mm]", height=230)
        fe.line("x", "Y", source=self.edge_src, color="#999", line_width=1, legend_label="edge")
        fe.scatter("x", "Y", source=self.edge_c_src, size=3, color="#1f77b4", legend_label="edge in contact")
        fe.line(
            "x",
            "Y",
            source=self.circle_src,
            color="#d62728",
            line_dash="dashed",
            line_width=2,
            legend_label="fitted circle",
        )
        fe.legend.location = "top_left"
        fe.legend.label_text_font_size = "8pt"
        self.fig_edge = fe

    def _build_turn_figures(self):
        """The whole turn: radius and max pressure over the traverse angle."""
        # the whole turn
        self.sw_src = ColumnDataSource(dict(beta=[], r=[], p=[]))
        fr = _fig("Turn radius along the turn", "traverse angle β [°]", "r [m]", height=210)
        fr.line("beta", "r", source=self.sw_src, line_width=2)
        fr.scatter("beta", "r", source=self.sw_src, size=4)
        fpm = _fig(
            "Max pressure along the turn",
            "traverse angle β [°]",
            "max p [kPa]",
            height=210,
            x_range=fr.x_range,
        )
        fpm.line("beta", "p", source=self.sw_src, line_width=2, color="#d62728")
        fpm.scatter("beta", "p", source=self.sw_src, size=4, color="#d62728")
        self.sw_py = Span(
            location=0, dimension="width", line_dash="dotted", line_color="black", visible=False
        )
        fpm.add_layout(self.sw_py)
        self.beta_spans = [
            Span(location=90, dimension="height", line_color="green", line_width=2) for _ in range(2)
        ]
        fr.add_layout(self.beta_spans[0])
        fpm.add_layout(self.beta_spans[1])
        self.fig_sw_r, self.fig_sw_p = fr, fpm
        self.sweep_progress = pn.indicators.Progress(
            value=0, max=len(SWEEP_ANGLES), width=200, bar_color="primary", visible=False
        )
        self.sweep_status = pn.pane.HTML("", css_classes=["sc-sweep-status"])

    def _build_diagram_figure(self):
        """The carving diagram, with the skiing-equation limit and the current case."""
        # the carving diagram
        self.d_mapper = LinearColorMapper(palette=Turbo256, low=0, high=1, nan_color="#dddddd")
        fd = _fig(
            "Carving diagram: max pressure (grey: no carved turn)",
            "speed v [m/s]",
            "traverse angle β [°]",
            height=300,
        )
        self.d_src = ColumnDataSource(
            dict(image=[np.full((2, 2), np.nan)], x=[0.0], y=[0.0], dw=[1.0], dh=[1.0])
        )
        fd.image(image="image", x="x", y="y", dw="dw", dh="dh", color_mapper=self.d_mapper, source=self.d_src)
        self.d_seq_src = ColumnDataSource(dict(v=[], beta=[]))
        fd.line(
            "v",
            "beta",
            source=self.d_seq_src,
            color="black",
            line_dash="dashed",
            line_width=2,
            legend_label="skiing-equation limit",
        )
        self.d_contour = None
        self.d_now = ColumnDataSource(dict(v=[self.speed.value], beta=[self.traverse.value]))
        fd.scatter(
            "v",
            "beta",
            source=self.d_now,
            size=12,
            marker="x",
            line_width=3,
            color="white",
            legend_label="current",
        )
        fd.add_layout(ColorBar(color_mapper=self.d_mapper, title="max k e [kPa]", width=12), "right")
        fd.legend.location = "bottom_right"
        fd.legend.background_fill_alpha = 0.7
        fd.legend.label_text_font_size = "8pt"
        self.fig_diagram = fd
        self.diagram_progress = pn.indicators.Progress(
            value=0, max=37, width=200, bar_color="primary", visible=False
        )
        self.diagram_status = pn.pane.HTML("", css_classes=["sc-diagram-status"])

    def _show_numbers(self, res, inp: Inputs | None = None):
        if res is None or inp is None:  # (a result comes with its inputs)
            self.numbers.object = "<table class='sc-table'><tr><td>no result</td></tr></table>"
            return
        static = isinstance(res, sc.Equilibrium)
        eq = res if static else res.equilibrium
        rows = []
        if static:
            rows += [
                ("turn radius r", "radius", _fmt(eq.turn_radius, ".2f", "m")),
                ("edging angle φ₀", "edging", _fmt(eq.edging_angle_deg, ".1f", "°")),
                ("edging moment Mx", "Mx", _fmt(eq.Mx, ".1f", "N m")),
            ]
        else:
            rows += [
                ("turn radius r", "radius", _fmt(res.radius, ".2f", "m")),
                ("skiing-equation radius", "r_seq", _fmt(res.r_seq, ".2f", "m")),
                ("edging angle φ", "edging", _fmt(res.edging_angle_deg, ".1f", "°")),
                ("normal / lateral force", "forces", f"{res.normal_force:.0f} N / {res.lateral_force:.0f} N"),
                ("edging moment Mx", "Mx", _fmt(res.edging_moment, ".1f", "N m")),
            ]
        rows += [
            ("max pressure", "pmax", _fmt(eq.max_pressure / 1e3, ".1f", "kPa")),
            ("contact ratio", "contact", _fmt(100 * eq.contact_ratio, ".1f", "%")),
        ]
        if eq.yield_pressure is not None:
            rows.append(("yield margin max k e / p_y", "margin", _fmt(eq.yield_margin, ".2f")))
        if res.shear_margin is not None:
            rows.append(("shear margin L / C", "shear", _fmt(res.shear_margin, ".2f")))
        body = "".join(
            f"<tr><td>{html.escape(label)}</td><td class='sc-value' data-q='{q}'>{html.escape(v)}</td></tr>"
            for label, q, v in rows
        )
        if eq.yield_pressure is not None or eq.shear_strength is not None:
            verdict = res.verdict()
            cls = "sc-verdict-carves" if verdict.startswith("carves") else "sc-verdict-skids"
            body += f"<tr><td>verdict</td><td class='{cls}' data-q='verdict'>{html.escape(verdict)}</td></tr>"
        self.numbers.object = (
            f"<div class='sc-case' data-q='case'>{html.escape(describe(inp))}</div>"
            f"<table class='sc-table'>{body}</table>"
        )

    @without_property_validation  # the arrays are ours and well formed: ~2x faster
    def _draw_equilibrium(self, eq):
        xu, yu, img = pressure_image(eq)
        dy = yu[1] - yu[0]
        dx = xu[1] - xu[0]
        self.p_src.data = dict(
            image=[img.astype(np.float32)],
            x=[xu[0] - dx / 2],
            y=[1e3 * (yu[0] - dy / 2)],
            dw=[xu[-1] - xu[0] + dx],
            dh=[1e3 * (yu[-1] - yu[0] + dy)],
        )
        self.p_mapper.high = max(eq.max_pressure / 1e3, 1e-3)  # the library's max, not the image's
        self.outline_src.data = dict(x=eq.x, top=1e3 * eq.half_width, bottom=-1e3 * eq.half_width)
        self.h_src.data = dict(x=eq.x, h=1e3 * eq.h, phi=np.degrees(eq.phi))
        Y = 1e3 * eq.edge_Y
        c = eq.edge_contact
        self.edge_src.data = dict(x=eq.x, Y=Y)
        self.edge_c_src.data = dict(x=eq.x[c], Y=Y[c])
        circ = dict(x=[], Y=[])
        if eq.turn_radius is not None and c.sum() >= 3:
            xc, yc, r = _kasa_circle(eq.x[c], eq.edge_Y[c])
            xs = eq.x[c]
            xx = np.linspace(xs.min(), xs.max(), 200)
            side = 1.0 if yc < eq.edge_Y[c].mean() else -1.0
            under = np.clip(r**2 - (xx - xc) ** 2, 0, None)
            circ = dict(x=xx, Y=1e3 * (yc + side * np.sqrt(under)))
            self.fig_edge.title.text = (
                f"Loaded edge projected on the snow; fitted circle r = {eq.turn_radius:.2f} m"
            )
        else:
            self.fig_edge.title.text = "Loaded edge projected on the snow (no circle: no edged contact)"
        self.circle_src.data = circ

    def _draw_sweep(self, job: _Job[sc.TurnSweep]):
        sw = job.value()
        self.sw_src.data = dict(
            beta=sw.traverse_deg,
            r=sw.column("radius"),
            p=np.array([t.max_pressure for t in sw.turns], float) / 1e3,
        )
        py = job.inputs.snow.yield_pressure
        self.sw_py.visible = py is not None
        if py is not None:
            self.sw_py.location = py / 1e3
        msg = f"whole turn: {len(sw.turns)} angles in {job.seconds:.2f} s"
        if sw.stop_reason:
            msg += f"; {sw.stop_reason}"
        self.sweep_status.object = self._done_html["sweep"] = (
            f"<span style='color:#555' data-q='sweep-done'>{html.escape(msg)}</span>"
        )

    def _draw_diagram(self, job: _Job[sc.CarvingDiagram]):
        d = job.value()
        v, b = d.speed, d.traverse_deg
        dv, db = v[1] - v[0], b[1] - b[0]
        z = d.max_pressure / 1e3
        self.d_src.data = dict(
            image=[z], x=[v[0] - dv / 2], y=[b[0] - db / 2], dw=[v[-1] - v[0] + dv], dh=[b[-1] - b[0] + db]
        )
        ok = np.isfinite(z)
        self.d_mapper.low = float(z[ok].min()) if ok.any() else 0.0
        self.d_mapper.high = float(z[ok].max()) if ok.any() else 1.0
        lim = np.asarray(d.skiing_equation_limit, float)
        self.d_seq_src.data = dict(v=lim, beta=b)
        py = d.yield_pressure
        data = None
        if py is not None and ok.any() and z[ok].min() < py / 1e3 < z[ok].max():
            data = contour_data(v, b, np.where(ok, z, np.nan), levels=[py / 1e3])
        if self.d_contour is None and data is not None and py is not None:  # (data implies py)
            self.d_contour = self.fig_diagram.contour(
                v, b, np.where(ok, z, np.nan), levels=[py / 1e3], line_color="white", line_width=2
            )
        elif self.d_contour is not None:
            if data is not None:
                self.d_contour.set_data(data)
            self.d_contour.visible = data is not None
        n = d.status.size
        self.diagram_status.object = self._done_html["diagram"] = (
            f"<span style='color:#555' data-q='diagram-done'>diagram: {d.traverse_deg.size} × {d.speed.size} "
            f"cells in {job.seconds:.1f} s, carved {(d.status == 0).sum()}/{n}"
            + (f"; white line: p_y = {py / 1e3:.0f} kPa" if data is not None and py is not None else "")
            + "</span>"
        )
