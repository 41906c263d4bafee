"""Issue 19: a new ski's discretisation by the compiled kernels (the same numbers as the
numpy code, bit for bit), the sidecut radius a catalogue ski can have, and the ski/layup
commands' outputs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.equilibrium import ski_arrays
from skicarve.cli import main
from skicarve.model.catalogue import MIN_CONTACT_SHARE, catalogue_ski, sidecut_radius_range
from skicarve.model.geometry import sidecut_depth
from skicarve.solvers import _kernels
from skicarve.solvers import discretisation as D

EXAMPLES = Path(__file__).parents[1] / "examples"


def _run(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _skis():
    """Skis of different shapes: catalogue skis (short, long, measured EI, mounted off the
    waist), the paper's reconstructions and a layup's."""
    skis = [
        catalogue_ski(),
        catalogue_ski(length=1.55, sidecut_radius=11.3, EI_max=800.0, flex=None),
        catalogue_ski(length=1.86, sidecut_radius=21.0, camber_height=0.0, mount_offset=0.03),
        catalogue_ski(EI_points=[(-0.5, 120.0), (0.0, 700.0), (0.6, 90.0)], n_stations=37),
        sc.builtin_ski("A"),
        sc.builtin_ski("B"),
        sc.layup_to_ski(sc.load_layup(EXAMPLES / "layup_allmountain.toml"))[0],
    ]
    return skis


def _parts(d):
    m, s = d.mesh, d.sections
    out = {k: getattr(m, k) for k in ("nodes", "le", "xg", "wg", "N", "dN", "d2N")}
    out.update({k: getattr(s, k) for k in ("half_width", "camber", "EI", "GJ", "line_density")})
    out.update(force=s.force_shape, moment=s.moment_shape, x=d.x, zero=m.zero_node)
    for k in ("Kh", "Kp", "rho_g", "dR_dMx", "w_nodes", "c_nodes", "st_e", "st_x", "st_jc", "st_jw", "i0"):
        out[k] = s._c[k]
    out.update({f"kernel_profile {i}": v for i, v in enumerate(s._kernel_profile)})
    out.update({f"start_profile {i}": v for i, v in enumerate(d.start_profile)})
    out.update({f"sec_x {k}": v for k, v in d.sec_x.items()})
    assert all(not v.flags.writeable for v in d.sec_x.values())
    return out


@pytest.fixture
def kernels_off_then_on():
    """Switch between the numpy discretisation (kernels not loaded) and the compiled one."""
    pytest.importorskip("numba")
    if _kernels.load() is None:
        pytest.skip("the compiled kernels do not build here")

    def use(compiled: bool):
        D._GRIDS.clear()
        if compiled:
            _kernels.load()
        else:
            _kernels.load.cache_clear()
        assert (D._compiled() is not None) == compiled

    yield use
    _kernels.load()


@pytest.mark.parametrize("n_elements", [200, 57, 8])
def test_compiled_discretisation_is_the_numpy_one_bit_for_bit(kernels_off_then_on, n_elements):
    """Mesh, basis, load shapes, sections, stiffness, the solver's parts and the default
    start's profile: every number the same, on seven ski shapes and three meshes."""
    for ski in _skis():
        a = ski_arrays(ski)
        kernels_off_then_on(False)
        ref = _parts(D.Discretisation(a, n_elements, 0.15))
        kernels_off_then_on(True)
        new = _parts(D.Discretisation(a, n_elements, 0.15))
        for k in ref:
            r, n = np.asarray(ref[k]), np.asarray(new[k])
            assert r.dtype == n.dtype and r.shape == n.shape, (ski.name, k)
            np.testing.assert_array_equal(n, r, err_msg=f"{ski.name}: {k}")


def test_a_new_ski_solves_to_the_same_numbers_either_way(kernels_off_then_on):
    snow = sc.LinearSnow(1e7)
    ski = catalogue_ski(sidecut_radius=13.7, EI_max=720.0)
    out = []
    for compiled in (False, True):
        kernels_off_then_on(compiled)
        D.discretise.cache_clear()
        eq = sc.equilibrium(ski, snow, Fz=1100, edging_angle_deg=40, backend="numba")
        out.append((eq.Mx, eq.turn_radius, eq.max_pressure, eq.iterations))
    assert out[0] == out[1]


def test_kernel_helpers_follow_numpy():
    """np.interp (outside, at the stations, between), np.gradient (even and uneven
    spacing), np.mean (numpy's pairwise sum) and np.linspace, number for number."""
    pytest.importorskip("numba")
    if _kernels.load() is None:
        pytest.skip("the compiled kernels do not build here")
    from skicarve.solvers._kernels import discretise as kd

    rng = np.random.default_rng(7)
    xp = np.sort(rng.uniform(-1, 1, 30))
    fp = rng.normal(size=30)
    x = np.sort(np.concatenate([rng.uniform(-1.3, 1.3, 200), xp[::3], [xp[0], xp[-1]]]))
    np.testing.assert_array_equal(kd._interp_sorted(x, xp, fp), np.interp(x, xp, fp))
    for xs in (np.sort(rng.uniform(0, 2, 41)), np.linspace(0.0, 1.0, 17), np.arange(9.0)):
        f = rng.normal(size=xs.size)
        np.testing.assert_array_equal(kd._gradient(f, xs), np.gradient(f, xs))
    for n in (3, 8, 9, 21, 64, 127, 128):
        a = rng.uniform(0, 1, n) * 10.0 ** rng.integers(-4, 5)
        assert kd._mean(a) == np.mean(a)
    nodes = kd.nodes_with_zero(-0.8123, 0.9321, 95, 105)
    ref = np.concatenate([np.linspace(-0.8123, 0.0, 96), np.linspace(0.0, 0.9321, 106)[1:]])
    np.testing.assert_array_equal(nodes, ref)


# ----------------------------------------------------------------- the sidecut radius
def test_sidecut_radius_range_is_where_the_contact_length_fits():
    """At the bounds the built ski's contact length is half its length (the lower bound,
    accepted) or its length (refused); just inside, it builds."""
    length, S, W, T = 1.76, 0.110, 0.066, 0.100
    D_ = float(sidecut_depth(W, S, T))
    lo, hi = sidecut_radius_range(length, D_)
    ski = catalogue_ski(length=length, tip_width=S, waist_width=W, tail_width=T, sidecut_radius=lo)
    assert ski.contact_length == pytest.approx(MIN_CONTACT_SHARE * length, rel=1e-9)
    assert ski.sidecut_radius == pytest.approx(lo, rel=1e-6)
    assert math.sqrt(8 * D_ * hi) == pytest.approx(length, rel=1e-12)
    catalogue_ski(length=length, sidecut_radius=0.999 * hi)
    for R in (0.99 * lo, hi, 3.0):
        with pytest.raises(sc.InputError, match="sidecut_radius"):
            catalogue_ski(length=length, tip_width=S, waist_width=W, tail_width=T, sidecut_radius=R)


@pytest.mark.parametrize("radius", ["3", "25"])
def test_ski_new_refuses_a_radius_outside_the_range(tmp_path, capsys, radius):
    out = tmp_path / "x.toml"
    rc, _, err = _run(capsys, "ski", "new", str(out), "--length", "176", "--radius", radius)
    assert rc == 2 and not out.exists()
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "--radius" in err and "4.96 to 19.9 m" in err and f"got {radius}" in err


def test_ski_show_json_counts_stations_as_an_integer(capsys):
    rc, text, _ = _run(capsys, "ski", "show", "A", "--json")
    d = json.loads(text)
    assert rc == 0 and isinstance(d["stations"], int) and d["stations"] == sc.builtin_ski("A").x.size


def test_layup_writes_into_the_current_folder(tmp_path, capsys, monkeypatch):
    """Without --out the ski file goes where the command runs, not next to the layup."""
    monkeypatch.chdir(tmp_path)
    src = EXAMPLES / "layup_allmountain.toml"
    before = set(EXAMPLES.iterdir())
    rc, text, _ = _run(capsys, "layup", str(src))
    assert rc == 0
    assert (tmp_path / "layup_allmountain_ski.toml").is_file()
    assert set(EXAMPLES.iterdir()) == before
    assert str(tmp_path / "layup_allmountain_ski.toml") in text
    sc.load_ski(tmp_path / "layup_allmountain_ski.toml")
