"""Studies at scale (issue 17): study files, the one sweep engine, Dask, resuming.

The cluster tests start a LocalCluster of two single-threaded worker processes (marked
``cluster``); on a loaded 2-core machine they take tens of seconds, so every wait has a
generous timeout. They skip only where the ``sweep`` extra is not installed (CI installs it).
"""

import math
import os
import pickle
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import local_cluster_client

import skicarve as sc
from skicarve._errors import InputError
from skicarve.analyses.equilibrium import ski_arrays
from skicarve.solvers.discretisation import discretise
from skicarve.studies import load_study, open_results, plan
from skicarve.studies._engine import Parts, RunInfo

xr = pytest.importorskip("xarray")

TURN_STUDY = {
    "compute": "turn",
    "axes": {
        "ski": ["A", "B"],
        # traverse before speed, so the inner (warm-start) axis is not the last dimension
        "traverse_deg": {"start": 30, "stop": 150, "step": 60},
        "snow": "hard",
        "mass": [70, 90],
        "slope_deg": 20,
        "speed": [7.0, 11.0],
    },
    "options": {"n_elements": 60},
}


def bitwise_equal(a, b):
    """Two datasets hold the same variables, coordinates and attributes, with floats equal
    bit for bit (NaN where NaN)."""
    assert a.identical(b)
    for name in a.variables:
        x, y = a[name].values, b[name].values
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), name
        else:
            assert np.array_equal(x, y), name
    return True


@pytest.fixture(scope="module")
def serial():
    return sc.sweep(TURN_STUDY)


# ------------------------------------------------------------------- study files
def test_study_forms_and_dimensions():
    s = load_study(TURN_STUDY)
    assert s.dims == ("ski", "traverse_deg", "mass", "speed")
    assert s.shape == (2, 3, 2, 2) and s.n_cells == 24
    assert s.inner == "traverse_deg"
    assert s.axis("traverse_deg").values == (30.0, 90.0, 150.0)
    assert s.axis("slope_deg").scalar
    lin = load_study(
        {**TURN_STUDY, "axes": {**TURN_STUDY["axes"], "speed": {"start": 6, "stop": 14, "num": 5}}}
    )
    assert lin.axis("speed").values == (6.0, 8.0, 10.0, 12.0, 14.0)
    # one task per line (ski x mass x speed), each along the inner axis
    tasks = plan(s)
    assert len(tasks) == 8 and all(len(t.lines[0].values) == 3 for t in tasks)


EXAMPLE_STUDY = Path(__file__).parent.parent / "examples" / "study_turns.toml"


def s_doc():
    from skicarve.io.ski_files import read_toml

    return read_toml(EXAMPLE_STUDY, "study")


def test_the_example_study_file():
    s = load_study(EXAMPLE_STUDY)
    assert s.n_cells == 624 and s.dims == ("ski", "snow", "mass", "speed", "traverse_deg")
    # lines_per_task "auto": ~100 cells per task but at least 16 tasks: 3 lines of 13 angles
    assert s.lines_per_task == 3 and len(plan(s)) == 16
    assert len(plan(load_study({**s_doc(), "options": {"lines_per_task": 1}}))) == 48


def test_catalogue_axes_build_the_skis():
    s = load_study(
        {
            "compute": "turn",
            "catalogue": {"length": 1.65},
            "axes": {
                "ski.EI_max": [400, 800],
                "ski.sidecut_radius": [12.0, 14.0, 16.0],
                "snow": "hard",
                "mass": 80,
                "slope_deg": 20,
                "speed": 9,
                "traverse_deg": 90,
            },
        }
    )
    assert len(s.skis) == 6 and s.dims == ("ski.EI_max", "ski.sidecut_radius")
    # C order: EI_max outer, sidecut radius inner
    assert [round(k.sidecut_radius) for k in s.skis[:3]] == [12, 14, 16]
    assert s.skis[3].EI.max() == pytest.approx(800)
    assert s.skis[0].length == pytest.approx(1.65)


@pytest.mark.parametrize(
    "patch, field, words",
    [
        ({"speeed": 9}, "axes.speeed", "did you mean 'speed'"),
        ({"mass": "eighty"}, "axes.mass", "expected a number"),
        ({"mass": [60, True]}, "axes.mass[1]", "expected a number"),
        ({"mass": []}, "axes.mass", "is empty"),
        ({"mass": [60, 400]}, "axes.mass[1]", "(0, 300] kg"),
        ({"traverse_deg": {"start": 0, "stop": 180, "step": 7}}, "axes.traverse_deg.step", "does not divide"),
        ({"speed": {"start": 6, "stop": 14}}, "axes.speed", "exactly one of num and step"),
        ({"Fz": 1000}, "axes.Fz", "is not an axis of compute = 'turn'"),
        ({"snow": "slush"}, "axes.snow", "unknown snow"),
        ({"ski": ["A", "nothere.toml"]}, "axes.ski[1]", "no such ski file"),
        ({"ski.EI_max": [500]}, 'axes."ski.EI_max"', "not both"),
    ],
)
def test_bad_studies_name_the_field(patch, field, words):
    doc = {**TURN_STUDY, "axes": {**TURN_STUDY["axes"], **patch}}
    with pytest.raises(InputError) as info:
        load_study(doc)
    assert info.value.field == field
    assert words in str(info.value)


def test_bad_catalogue_value_names_the_axis():
    doc = {
        "compute": "turn",
        "axes": {
            "ski.sidecut_radius": [15, -1],
            "snow": "hard",
            "mass": 80,
            "slope_deg": 20,
            "speed": 9,
            "traverse_deg": 90,
        },
    }
    with pytest.raises(InputError) as info:
        load_study(doc)
    assert info.value.field == 'axes."ski.sidecut_radius"'


def test_too_many_cells_need_force():
    doc = {
        "compute": "turn",
        "axes": {
            "ski": "A",
            "snow": "hard",
            "mass": {"start": 50, "stop": 100, "num": 500},
            "slope_deg": 20,
            "speed": {"start": 5, "stop": 15, "num": 500},
            "traverse_deg": 90,
        },
    }
    with pytest.raises(InputError, match="250,000 cells exceed 100,000"):
        sc.sweep(doc)


# ------------------------------------------------------------------ the engine
def test_cells_are_the_turns_of_turn_sweep(serial):
    """Each line of the study equals turn_sweep of the same case (the same warm starts),
    whatever the order of the dimensions: the assembly puts every cell in its place."""
    for ski in ("A", "B"):
        for mass in (70, 90):
            for speed in (7.0, 11.0):
                sw = sc.turn_sweep(
                    sc.builtin_ski(ski),
                    sc.snow_preset("hard"),
                    mass=mass,
                    speed=speed,
                    slope_deg=20,
                    traverse_deg=[30, 90, 150],
                    n_elements=60,
                )
                cells = serial.sel(ski=ski, mass=mass, speed=speed)
                for b, t in zip(sw.traverse_deg, sw.turns, strict=True):
                    c = cells.sel(traverse_deg=b)
                    assert int(c.status) == t.status
                    assert float(c.radius) == t.radius
                    assert float(c.max_pressure) == t.max_pressure
                    shear = t.shear_margin is not None and t.shear_margin > 1
                    pressure = t.equilibrium.yield_exceeded
                    expected = "skids (shear)" if shear else ("skids (pressure)" if pressure else "carves")
                    assert str(c.verdict.values) == expected
                    assert int(c.skid_status) == t.skid_status
                    assert float(c.shear_margin) == t.shear_margin
                missing = set(cells.traverse_deg.values) - set(sw.traverse_deg)
                for b in missing:  # no carved turn there: status 4 or 5 and no numbers
                    assert int(cells.sel(traverse_deg=b).status) in (4, 5)
                    assert math.isnan(float(cells.sel(traverse_deg=b).radius))


def test_dataset_units_sources_and_tidy_table(serial):
    assert serial.radius.attrs["units"] == "m"
    assert serial.max_pressure.attrs["units"] == "Pa"
    assert serial.speed.attrs["units"] == "m s-1"
    assert "Kaps" in serial.attrs["source"]
    meanings = serial.status.attrs["flag_meanings"].split()
    assert meanings[0] == "converged" and len(meanings) == len(serial.status.attrs["flag_values"])
    df = serial.to_dataframe()
    assert len(df) == 24 and {"radius", "verdict", "status"} <= set(df.columns)


def test_netcdf_round_trip_keeps_strings_and_bits(serial, tmp_path):
    from skicarve.studies import save

    save(serial, tmp_path / "r.nc")
    back = open_results(tmp_path / "r.nc")
    assert bitwise_equal(serial, back)
    assert set(np.unique(back.verdict.values)) <= {"carves", "skids (pressure)", "skids (shear)", "unknown"}


def test_equilibrium_study_against_cold_solves():
    ds = sc.sweep(
        {
            "compute": "equilibrium",
            "axes": {"ski": "A", "snow": "medium", "Fz": [800, 1400], "edging_angle_deg": [20, 40, 60]},
        }
    )
    assert ds.Mx.dims == ("Fz", "edging_angle_deg")
    for fz in (800, 1400):
        for phi in (20, 40, 60):
            eq = sc.equilibrium(sc.builtin_ski("A"), sc.snow_preset("medium"), Fz=fz, edging_angle_deg=phi)
            c = ds.sel(Fz=fz, edging_angle_deg=phi)
            assert int(c.status) == eq.status == 0
            # warm-started in the study, cold here: the same solution to the solver tolerance
            assert float(c.Mx) == pytest.approx(eq.Mx, rel=1e-6)
            assert float(c.contact_ratio) == pytest.approx(eq.contact_ratio, rel=1e-5)


def test_limit_study_equals_carving_limit():
    ds = sc.sweep(
        {
            "compute": "limit",
            "axes": {"ski": "A", "snow": "hard", "mass": 80, "slope_deg": 20, "traverse_deg": [45, 90]},
            "options": {"n_elements": 80},
        }
    )
    for b in (45, 90):
        lim = sc.carving_limit(sc.builtin_ski("A"), sc.snow_preset("hard"), 80, 20, b, n_elements=80)
        c = ds.sel(traverse_deg=b)
        assert float(c.limit_speed) == lim.speed
        assert int(c.status) == lim.status


def test_pickled_skis_hit_the_content_keyed_cache():
    ski = sc.builtin_ski("B")
    first = discretise(ski_arrays(ski), 77)
    copy = pickle.loads(pickle.dumps(ski))
    assert copy is not ski
    hits = discretise.cache_info().hits
    again = discretise(ski_arrays(copy), 77)
    assert again is first
    assert discretise.cache_info().hits == hits + 1


def test_interrupted_run_resumes_bitwise(serial, tmp_path):
    out = tmp_path / "r.nc"
    calls = []

    def stop_after_three(done, total):
        calls.append(done)
        if len(calls) == 4:  # the first call reports what was loaded (nothing)
            raise KeyboardInterrupt

    out2 = out
    with pytest.raises(KeyboardInterrupt):
        sc.sweep(TURN_STUDY, out=out2, progress=stop_after_three)
    parts = Parts(out2, load_study(TURN_STUDY).key)
    assert len(parts.done()) == 3 and not out2.exists()
    info = RunInfo()
    ds = sc.sweep(TURN_STUDY, out=out2, info=info)
    assert info.tasks_loaded == 3 and info.tasks == 5
    assert bitwise_equal(ds, serial)
    assert bitwise_equal(open_results(out2), serial)
    assert not parts.folder.exists()  # removed once the results are written


def test_a_damaged_part_is_computed_again(serial, tmp_path):
    out = tmp_path / "r.nc"
    sc.sweep(TURN_STUDY, out=out, keep_parts=True)
    parts = Parts(out, load_study(TURN_STUDY).key)
    parts.path(2).write_bytes(b"not an npz file")  # e.g. a disk that filled up
    np.savez(parts.path(5), radius=np.zeros(2))  # a part of the wrong shape
    info = RunInfo()
    ds = sc.sweep(TURN_STUDY, out=out, info=info)
    assert info.tasks_loaded == 6 and info.tasks == 2
    assert bitwise_equal(ds, serial)


def test_a_changed_study_does_not_reuse_parts(tmp_path):
    out = tmp_path / "r.nc"
    a = load_study(TURN_STUDY)
    b = load_study({**TURN_STUDY, "axes": {**TURN_STUDY["axes"], "slope_deg": 25}})
    assert Parts(out, a.key).folder != Parts(out, b.key).folder


# --------------------------------------------------------------------- clusters
@pytest.fixture(scope="module")
def client():
    with local_cluster_client() as c:
        yield c


class _Worker:
    def __init__(self, status):
        import enum

        self.status = enum.Enum("Status", [status])[status]


@pytest.mark.parametrize(
    "status, msg, kept",
    [
        ("closing", "Failed to communicate with scheduler during heartbeat.", False),
        ("closing_gracefully", "Failed to communicate with scheduler during heartbeat.", False),
        ("closed", "Failed to communicate with scheduler during heartbeat.", False),
        ("running", "Failed to communicate with scheduler during heartbeat.", True),  # not shutdown
        ("paused", "Failed to communicate with scheduler during heartbeat.", True),
        ("closing", "Unexpected exception during heartbeat. Closing worker.", True),  # another error
        ("closing", "Compute Failed", True),
    ],
)
def test_worker_filter_drops_only_the_heartbeat_of_a_closing_worker(status, msg, kept):
    import logging

    from skicarve.analyses._worker_setup import ShutdownHeartbeatFilter

    worker = _Worker(status)
    record = logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, msg, None, None)
    assert ShutdownHeartbeatFilter(worker).filter(record) is kept


HEARTBEAT_AT_SHUTDOWN = """
import asyncio, sys, time
import dask
from distributed import Client, LocalCluster
from skicarve.analyses.design_tasks import WORKER_CONFIG as DESIGN_CONFIG
from skicarve.studies._schedulers import WORKER_CONFIG

if __name__ == "__main__":
    cfg = {"skicarve": dict(WORKER_CONFIG), "design": dict(DESIGN_CONFIG)}.get(sys.argv[1], {})
    cfg["distributed.logging.distributed"] = "error"  # the workers log only errors, as in the CLI
    with dask.config.set(cfg), LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        orig = cluster.scheduler.handlers["heartbeat_worker"]

        async def slow(*args, **kw):  # a loaded scheduler: every heartbeat answered after 3 s
            await asyncio.sleep(3.0)
            return orig(*args, **kw)

        cluster.scheduler.handlers["heartbeat_worker"] = slow
        with Client(cluster) as c:
            assert c.submit(sum, [1, 2]).result() == 3
            time.sleep(2.0)  # the workers' heartbeats are in flight when the cluster closes
    print("closed")
"""


@pytest.mark.cluster
def test_closing_workers_heartbeat_error_stays_off_the_terminal(tmp_path):
    """Why Dask's ERROR tracebacks reached the terminal after a successful local run: a
    worker closed while its heartbeat was in flight (a slow scheduler, as under load), the
    heartbeat failed on the closed connection and distributed.worker logged it at ERROR,
    with a traceback, on the worker's stderr. Reproduced here by a scheduler that answers
    heartbeats after 3 s: without skicarve's worker configuration the record appears, with
    it (the preload skicarve.analyses._worker_setup) it does not, and nothing else is lost;
    the design's LocalCluster (analyses.design_tasks) has the same preload (it had none)."""
    pytest.importorskip("distributed")
    script = tmp_path / "heartbeat.py"
    script.write_text(HEARTBEAT_AT_SHUTDOWN)
    err = {}
    for config in ("dask", "skicarve", "design"):
        p = subprocess.run(
            [sys.executable, str(script), config], capture_output=True, text=True, env=ENV, timeout=600
        )
        assert p.returncode == 0 and p.stdout.strip() == "closed", p.stderr
        err[config] = p.stderr
    heartbeat = "Failed to communicate with scheduler during heartbeat."
    assert heartbeat in err["dask"] and "CommClosedError" in err["dask"]  # the cause, reproduced
    for config in ("skicarve", "design"):
        assert heartbeat not in err[config] and "Traceback" not in err[config], err[config]


@pytest.mark.cluster
def test_local_cluster_equals_serial(client, serial):
    info = RunInfo()
    ds = sc.sweep(TURN_STUDY, scheduler=client, info=info)
    assert info.tasks == 8
    assert bitwise_equal(ds, serial)
    # each worker process loaded the kernels once (not once per task) and reused them
    loads = client.run(_kernel_loads)
    assert len(loads) == 2
    if os.environ.get("SKICARVE_NUMBA", "").strip() != "0":  # else the kernels are never asked for
        for misses, hits in loads.values():
            assert misses == 1 and hits > 0


def _kernel_loads():
    from skicarve.solvers import _kernels

    info = _kernels.load.cache_info()
    return info.misses, info.hits


@pytest.mark.cluster
def test_killed_worker_is_replaced_and_no_cell_is_lost(client, serial, tmp_path):
    pids = client.run(os.getpid)
    killed = []

    def kill_one(done, total):
        if done > 0 and not killed:  # after the first finished task, mid-study
            pid = next(iter(pids.values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    out = tmp_path / "r.nc"
    info = RunInfo()
    ds = sc.sweep(TURN_STUDY, scheduler=client, out=out, progress=kill_one, info=info)
    assert killed
    assert info.tasks == 8 and info.cells == 24  # each task's result taken once
    assert bitwise_equal(ds, serial)
    assert bitwise_equal(open_results(out), serial)
    client.wait_for_workers(2, timeout=300)  # the nanny restarted the killed worker
    assert killed[0] not in client.run(os.getpid).values()


# ------------------------------------------------------------------ command line
ENV = {
    **os.environ,
    "PYTHONWARNINGS": "",
    "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "180s",
    "DASK_DISTRIBUTED__COMM__TIMEOUTS__TCP": "180s",
}


#: The start of a record of Dask's own logging (``distributed.admin.log-format``, in the
#: scheduler and in every worker process): ``2026-12-20 13:55:01,123 - distributed.worker
#: - ERROR - ...``, a traceback on the lines below when logged with one.
DASK_RECORD = re.compile(
    r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3} - ((?:distributed|tornado)[\w.]*) - (\w+) - ", re.M
)


def dask_records(stderr: str) -> list[tuple[str, str, str]]:
    """``stderr`` cut into Dask's log records, ``(logger, level, text)`` each (a traceback
    is part of its record); text before the first record is returned as ``("", "", text)``."""
    starts = [m.start() for m in DASK_RECORD.finditer(stderr)]
    out = []
    if stderr[: starts[0] if starts else len(stderr)].strip():
        out.append(("", "", stderr[: starts[0] if starts else len(stderr)]))
    for a, b in zip(starts, [*starts[1:], len(stderr)][: len(starts)], strict=True):
        m = DASK_RECORD.match(stderr, a)
        assert m is not None
        out.append((m[1], m[2], stderr[a:b]))
    return out


def run(*args, cwd, timeout=600, dask_errors=False):
    """The command's exit code, stdout and stderr; no traceback on stderr, except, with
    ``dask_errors``, inside the records Dask itself logs at ERROR (see
    :func:`test_cli_local_equals_library_serial`)."""
    p = subprocess.run(
        [sys.executable, "-m", "skicarve", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=ENV,
        timeout=timeout,
    )
    if dask_errors:
        not_dask = [t for name, level, t in dask_records(p.stderr) if level not in ("ERROR", "CRITICAL")]
        assert not any("Traceback" in t for t in not_dask), p.stderr
    else:
        assert "Traceback" not in p.stderr, p.stderr
    return p.returncode, p.stdout, p.stderr


STUDY_TOML = """
compute = "turn"
[axes]
ski = ["A", "B"]
snow = "hard"
mass = 80
slope_deg = 20
speed = [7, 11]
traverse_deg = {start = 30, stop = 150, step = 60}
[options]
n_elements = 60
"""


@pytest.mark.parametrize(
    "body, words",
    [
        (
            "[axes]\nski = 'A'\nsnow = 'hard'\nmass = 80\nslope_deg = 20\nspeed = 9\ntraverse = 90\n",
            "axes.traverse: unknown key; did you mean 'traverse_deg'?",
        ),
        (
            "[axes]\nski = 'A'\nsnow = 'hard'\nmass = '80'\nslope_deg = 20\nspeed = 9\ntraverse_deg = 90\n",
            "axes.mass: expected a number, a non-empty list",
        ),
        (
            "[axes]\nski = 'A'\nsnow = 'hard'\nmass = []\nslope_deg = 20\nspeed = 9\ntraverse_deg = 90\n",
            "axes.mass: is empty",
        ),
        ("compute = 'turns'\n[axes]\n", "compute: expected one of 'turn', 'equilibrium', 'limit'"),
        (
            "[axes]\nski = 'A'\nsnow = 'hard'\nmass = {start = 50, stop = 100, num = 400}\nslope_deg = 20\n"
            "speed = {start = 5, stop = 15, num = 400}\ntraverse_deg = 90\n",
            "STUDY: 160,000 cells exceed the maximum 100,000; use --force",
        ),
    ],
)
def test_cli_bad_study_is_one_line_and_exit_2(tmp_path, body, words):
    (tmp_path / "s.toml").write_text(body)
    rc, out, err = run("sweep", "s.toml", "--out", "r.nc", cwd=tmp_path)
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], err
    assert not (tmp_path / "r.nc").exists()


def test_cli_unreachable_scheduler_before_any_work(tmp_path):
    (tmp_path / "s.toml").write_text(STUDY_TOML)
    rc, out, err = run("sweep", "s.toml", "--out", "r.nc", "--scheduler", "tcp://127.0.0.1:9", cwd=tmp_path)
    assert rc == 2, err
    assert err.startswith(
        "skicarve: error: --scheduler: cannot reach the Dask scheduler at tcp://127.0.0.1:9"
    )
    assert len(err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("r.nc*"))
    rc, out, err = run("sweep", "s.toml", "--out", "r.nc", "--scheduler", "bogus", cwd=tmp_path)
    assert rc == 2 and "--scheduler: expected serial, local or a Dask scheduler address" in err


def test_cli_out_must_be_nc_or_zarr(tmp_path):
    (tmp_path / "s.toml").write_text(STUDY_TOML)
    rc, out, err = run("sweep", "s.toml", "--out", "r.csv", cwd=tmp_path)
    assert rc == 2 and "--out: expected a .nc or .zarr file" in err


HINT = "pip install 'skicarve[sweep]'"


@pytest.mark.parametrize(
    "missing, extra, words",
    [
        ("xarray", [], f"sweep: needs the sweep extra (xarray is not installed): {HINT}"),
        (
            "distributed",
            ["--scheduler", "local"],
            f"--scheduler: needs the sweep extra (distributed is not installed): {HINT}",
        ),
        ("zarr", ["--out", "r.zarr"], "--out: needs zarr, which is not installed: pip install zarr"),
    ],
)
def test_cli_without_the_extra_says_what_to_install(tmp_path, capsys, monkeypatch, missing, extra, words):
    """Without the sweep extra the command blamed STUDY (user trial); now the error names
    what is missing and how to install it. The missing module is simulated: a None in
    sys.modules makes its import raise ModuleNotFoundError."""
    from skicarve.cli import main

    (tmp_path / "s.toml").write_text(STUDY_TOML)
    monkeypatch.setitem(sys.modules, missing, None)
    monkeypatch.chdir(tmp_path)
    rc = main(["sweep", "s.toml", "--out", "r.nc", "--scheduler", "serial", *extra])
    err = capsys.readouterr().err
    assert rc == 2
    assert err == f"skicarve: error: {words}\n"
    assert not list(tmp_path.glob("r.*"))
    # the study itself is fine: a dry run needs none of the extra
    assert main(["sweep", "s.toml", "--out", "r.nc", "--dry-run"]) == 0


@pytest.mark.cluster
def test_cli_local_equals_library_serial(tmp_path):
    pytest.importorskip("distributed")
    (tmp_path / "s.toml").write_text(STUDY_TOML)
    rc, out, err = run(
        "sweep",
        "s.toml",
        "--out",
        "r.nc",
        "--scheduler",
        "local",
        "--workers",
        "2",
        cwd=tmp_path,
        dask_errors=True,
    )
    assert rc == 0, err
    # Quiet: nothing of skicarve's own on stderr (no bar, no progress lines when it is not a
    # terminal, no message) and none of Dask's INFO and WARNING lines. What Dask logs at
    # ERROR is its own and is let through on purpose. This test once failed (under a load
    # average of 15) on "Failed to communicate with scheduler during heartbeat." with its
    # traceback: a worker closing while its heartbeat was in flight. That record is now
    # dropped in the workers while they close
    # (test_closing_workers_heartbeat_error_stays_off_the_terminal); a heartbeat that fails
    # while a worker runs is still logged, every task result arriving intact all the same,
    # which the bitwise comparison below checks.
    records = dask_records(err)
    assert all(name and level in ("ERROR", "CRITICAL") for name, level, _ in records), err
    assert "12 cells" in out and "saved to r.nc" in out
    want = sc.sweep(load_study(tmp_path / "s.toml"))
    assert bitwise_equal(open_results(tmp_path / "r.nc"), want)


def test_cli_summary_words_the_statuses_as_the_turn_command(tmp_path, capsys, monkeypatch):
    """The summary counts the cells per status in words ("no carved turn (skiing
    equation)", as ``skicarve turn`` says "no carved turn"), not the CF flag names, and
    gives the command's wall time."""
    import time

    import skicarve.cli._sweep as cli_sweep
    from skicarve.cli import main

    body = STUDY_TOML.replace("speed = [7, 11]", "speed = [7, 16]")  # 16 m/s: past the skiing equation
    (tmp_path / "s.toml").write_text(body)
    real_load = cli_sweep.load_study

    def slow_load(path):  # time outside the sweep itself, which the summary must count too
        time.sleep(0.3)
        return real_load(path)

    monkeypatch.setattr(cli_sweep, "load_study", slow_load)
    t0 = time.perf_counter()
    rc = main(["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "r.nc"), "--scheduler", "serial"])
    wall = time.perf_counter() - t0
    out = capsys.readouterr().out
    assert rc == 0
    took = float(re.search(r"cells in ([0-9.]+) s on serial", out)[1])
    assert 0.3 <= took <= wall + 0.05, out
    status = open_results(tmp_path / "r.nc")["status"].values
    n_no_turn = int((status == 4).sum())
    assert n_no_turn > 0 and int((status == 0).sum()) > 0
    assert f"{n_no_turn} no carved turn (skiing equation)" in out, out
    assert f"{int((status == 0).sum())} converged" in out
    assert "_" not in out.split(": ", 1)[1].split(";")[0], out  # no flag_meanings token


@pytest.mark.parametrize("compute", ["turn", "equilibrium", "limit"])
def test_every_status_code_has_words(compute):
    from skicarve.analyses.sweep import cell_status, cell_status_text

    words = cell_status_text(compute)
    assert set(words) == set(cell_status(compute))
    assert all(w and "_" not in w for w in words.values())


def test_dask_records_are_told_from_other_output():
    """The filter of test_cli_local_equals_library_serial, on the record that failed it."""
    heartbeat = (
        "2026-12-15 22:41:07,512 - distributed.worker - ERROR - Failed to communicate with "
        'scheduler during heartbeat.\nTraceback (most recent call last):\n  File "...", line 1\n'
        "distributed.comm.core.CommClosedError: in <TCP (closed)>: Stream is closed\n"
    )
    recs = dask_records(heartbeat)
    assert [(n, lv) for n, lv, _ in recs] == [("distributed.worker", "ERROR")]
    assert "CommClosedError" in recs[0][2]
    info = "2026-12-15 22:41:07,512 - distributed.scheduler - INFO - Receive client connection\n"
    assert [lv for _, lv, _ in dask_records(info + heartbeat)] == ["INFO", "ERROR"]
    assert dask_records("  progress: 4/12 cells\n" + heartbeat)[0][:2] == ("", "")
    assert dask_records("") == []
