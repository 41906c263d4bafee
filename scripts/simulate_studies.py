"""The simulation against the published runs (issue 16): Komissarov's critical slope,
the Innsbruck consecutive turns, and the slalom radii of Reid et al.

Prints tables; the numbers quoted in docs/simulate.md come from it. Run:
``python scripts/simulate_studies.py [critical|innsbruck|slalom ...]`` (all by default).

* **critical**: pure carving (no yield check, no shear capacity), the paper's balance
  control with edge changes at β = 150°, sixteen turns from 8 m/s, slopes 4–30°, skis A
  and B, k = 1.5e8 N/m³ (near-rigid), μ = 0.03, 0.05, 0.1: whether the speed settles
  and at what load factor T/N. Komissarov (arXiv:1812.02539) finds pure carving possible
  only below 8–20°, set mostly by μ, because the g-force of the settled turns becomes
  excessive; the slope where the settled run passes a load factor of 3 or 4 is our
  reading of "excessive" (**[choice]**).
* **innsbruck**: five turns on one slope, balance control, three presets with the
  yielding law and the edge's shear capacity (the preset's shear strength): carved share
  and speed per turn (Mössner et al. 2008: the first turn rather carved, strong skidding
  in the last as the speed grew).
* **slalom**: Reid et al. (2020): 19° slope, edge angles 65.7° (10 m course) and 71.0°
  (13 m course), measured minimum radii 3.96 and 4.94 m. A sine rhythm of that amplitude
  whose half period is the time between gates at 12 m/s; the smallest path radius, the
  smallest carved radius and R cos φ.
"""

from __future__ import annotations

import math
import sys

import numpy as np

import skicarve as sc
from skicarve.analyses.simulate import STOPPED


def _carving_run(ski, snow, mu, slope, n_turns=16):
    return sc.simulate(
        ski,
        snow,
        sc.Skier(mass=80, drag_area=0.5, friction=mu),
        slope_deg=slope,
        start_speed=8.0,
        control=sc.BalanceEdging(switch_traverse_deg=150, max_edging_deg=85),
        n_turns=n_turns,
        capacity="none",
        yield_check=False,
    )


def settled(run) -> dict:
    """What a pure-carving run on a slope gives: its status, whether the speed settled
    (the last two turns to the same side end within 1 % of each other's speed, or the
    skier stopped), the final speed and the largest load factor T/N and edging of its last
    two turns."""
    out = {"status": run.status, "message": run.message, "turns": len(run.turns)}
    if run.status == STOPPED or len(run.turns) < 4:
        out.update(settled=run.status == STOPPED, v=0.0, g=math.nan, phi=math.nan)
        return out
    v = [t.speed_out for t in run.turns]
    last = run.turn >= run.turn.max() - 1
    out.update(
        settled=run.status == 0 and abs(v[-1] - v[-3]) <= 0.01 * v[-3],
        v=v[-1],
        g=float(np.max(run.total_force[last] / run.normal_force[last])),
        phi=float(np.max(np.abs(run.edging_deg[last]))),
    )
    return out


def critical_slope(rows, limit):
    """The smallest slope of ``rows`` (slope, settled dict) at which pure carving ends:
    the run does not settle, or its load factor passes ``limit`` (interpolated)."""
    prev = None
    for slope, r in rows:
        bad = (not r["settled"]) or (r["g"] > limit if math.isfinite(r["g"]) else False)
        if bad:
            if prev is None:
                return slope
            p_slope, p = prev
            if r["settled"] and math.isfinite(p["g"]) and r["g"] > p["g"]:
                return p_slope + (limit - p["g"]) / (r["g"] - p["g"]) * (slope - p_slope)
            return slope
        prev = (slope, r)
    return None


def study_critical(slopes=tuple(range(4, 31, 2)), limits=(3.0, 4.0)):
    snow = sc.LinearSnow(1.5e8)
    print(
        "pure carving (balance control, edge change at β = 150°, 16 turns from 8 m/s, k = 1.5e8 N/m³, 80 kg,"
    )
    print("c_d A = 0.5 m²): the speed the run settles at, its largest load factor T/N and edging")
    summary = []
    for name in ("A", "B"):
        ski = sc.builtin_ski(name)
        for mu in (0.03, 0.05, 0.1):
            rows = []
            for a in slopes:
                r = settled(_carving_run(ski, snow, mu, a))
                rows.append((a, r))
                state = "settles" if r["settled"] else f"does not settle (status {r['status']})"
                print(
                    f"  ski {name} μ = {mu:4.2f} slope {a:4.1f}°: {state}, v = {r['v']:5.2f} m/s, "
                    f"T/N = {r['g']:4.2f}, φ = {r['phi']:4.1f}°",
                    flush=True,
                )
            summary.append((name, mu, [critical_slope(rows, lim) for lim in limits]))
    print("\ncritical slope of pure carving: where the settled run needs a load factor above the limit")
    for name, mu, crit in summary:
        txt = ", ".join(
            f"T/N <= {lim:g}: " + ("above 30°" if c is None else f"{c:4.1f}°")
            for lim, c in zip(limits, crit, strict=True)
        )
        print(f"  ski {name}  μ = {mu:4.2f}: {txt}")


def study_innsbruck(presets=("medium", "hard", "very-hard"), slope=22.0):
    ski = sc.builtin_ski("A")
    for preset in presets:
        snow = sc.snow_preset(preset, law="yielding")
        run = sc.simulate(
            ski,
            snow,
            sc.Skier(mass=80),
            slope_deg=slope,
            start_speed=8.0,
            control=sc.BalanceEdging(switch_traverse_deg=150),
            n_turns=5,
        )
        print(
            f"\nInnsbruck scenario: ski A, snow {preset} (yielding law, its shear capacity), {slope}°, "
            f"from 8 m/s; {run.message}; "
            f"energy residual {run.energy_residual / run.potential_energy_lost:.1e}"
        )
        for t in run.turns:
            print(
                f"  turn {t.index}: {t.speed_in:5.2f} -> {t.speed_out:5.2f} m/s, "
                f"carved {100 * t.carved_share:5.1f} %, skid energy {t.energy_skid:7.0f} J, "
                f"r_min {t.min_path_radius:5.2f} m, edging up to {t.max_edging_deg:4.1f}°"
            )


def study_slalom():
    ski = sc.builtin_ski("A")
    print("\nslalom (Reid et al. 2020): 19°, 12 m/s, sine edging, half period = gate spacing / 12 m/s")
    for phi, gate, measured in ((65.7, 10.0, 3.96), (71.0, 13.0, 4.94)):
        for snow_name, snow in (
            ("k = 1.5e8", sc.LinearSnow(1.5e8)),
            ("k = 1e9", sc.LinearSnow(1e9)),
            ("hard, yielding", sc.YieldingSnow(3e8, yield_pressure=220e3)),
        ):
            run = sc.simulate(
                ski,
                snow,
                sc.Skier(mass=80),
                slope_deg=19,
                start_speed=12.0,
                start_heading_deg=60,
                control=sc.SineEdging(amplitude_deg=phi, period_s=2 * gate / 12.0),
                n_turns=4,
                capacity="none",
                yield_check=False,
            )
            rp = min((t.min_path_radius for t in run.turns[1:]), default=math.nan)
            rc = min((t.min_carved_radius for t in run.turns[1:]), default=math.nan)
            rh = ski.sidecut_radius * math.cos(math.radians(phi))
            print(
                f"  {phi:4.1f}° ({gate:g} m), {snow_name}: path r_min {rp:5.2f} m, carved r_min {rc:5.2f} m, "
                f"R cos φ {rh:5.2f} m, measured {measured} m; status {run.status}, "
                f"carved {100 * run.carved_share:.0f} %"
            )
    # with a shear capacity: skidding widens the path (the lateral force is limited)
    snow = sc.LinearSnow(1.5e8)
    run = sc.simulate(
        ski,
        snow,
        sc.Skier(mass=80),
        slope_deg=19,
        start_speed=12.0,
        start_heading_deg=60,
        control=sc.SineEdging(amplitude_deg=65.7, period_s=2 * 10 / 12.0),
        n_turns=4,
        capacity=lambda eq: 1500.0,
        yield_check=False,
    )
    sk = ~run.carving & (np.abs(run.edging_deg) > 10)
    if sk.any():
        ratio = np.min(run.path_radius[sk] / run.carved_radius[sk])
        print(
            f"  65.7° with a capacity of 1500 N: carved {100 * run.carved_share:.0f} %, skidding path radius "
            f"at least {ratio:.2f} × the ski's arc where |φ| > 10°"
        )


if __name__ == "__main__":
    which = sys.argv[1:] or ["slalom", "innsbruck", "critical"]
    for w in which:
        {"critical": study_critical, "innsbruck": study_innsbruck, "slalom": study_slalom}[w]()
