"""The background build of the compiled kernels (skicarve.solvers._kernels.stamp, issue 20).

On a cold cache ``backend="auto"`` must answer at once with the numpy code, start one
detached build, and switch to the kernels when the build has stamped the cache. The
protocol (the stamp, the lock, a dead build's lock, a failed build, the switch off) is
tested in fresh processes with an empty ``NUMBA_CACHE_DIR`` and a fake build command (a
real build takes about a minute quiet, several under load); the real build end to end
runs when ``SKICARVE_TEST_BACKGROUND_BUILD=1`` (tests/README-style opt-in: it compiles
every kernel into an empty cache).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from skicarve.solvers._kernels import stamp

pytest.importorskip("numba")
pytest.importorskip("fcntl", reason="the background build needs fcntl (POSIX)")

#: The fake build: records that it ran, waits for a release file (or a delay), and
#: reports success unless FAKE_BUILD_FAIL is set; through the real stamp.run_build.
FAKE_BUILD = textwrap.dedent(
    """
    import os, sys, time
    from skicarve.solvers._kernels import stamp
    def build():
        with open(os.environ["FAKE_BUILD_RUNS"], "a") as f:
            f.write(f"{os.getpid()}\\n")
        release = os.environ.get("FAKE_BUILD_RELEASE", "")
        t = time.monotonic()
        while release and not os.path.exists(release) and time.monotonic() - t < 60:
            time.sleep(0.05)
        return not os.environ.get("FAKE_BUILD_FAIL")
    sys.exit(stamp.run_build(build))
    """
)

#: A process that solves on "auto" with the fake build and reports what it saw (JSON).
DRIVER = textwrap.dedent(
    """
    import functools, json, logging, sys, time
    logging.basicConfig(level=logging.INFO, stream=sys.stderr)
    import skicarve as sc
    from skicarve.solvers import _kernels
    from skicarve.solvers._kernels import stamp
    from skicarve.solvers.backend import kernels
    stamp.BUILD_COMMAND[:] = [sys.executable, "-c", sys.argv[1]]
    loads = []  # (the real load() would compile into the fake build's empty cache)
    _kernels.load = functools.cache(lambda: loads.append(1))
    A = sc.builtin_ski("example")
    r = sc.equilibrium(A, Fz=1200.0, edging_angle_deg=50.0)
    ref = sc.equilibrium(A, Fz=1200.0, edging_angle_deg=50.0, backend="numpy")
    out = dict(
        same=bool(r.Mx == ref.Mx and (r.h == ref.h).all() and r.converged),
        loaded=bool(loads),
        numba_imported="numba" in sys.modules,
        started=stamp._State.build is not None,
        ready=stamp.is_ready(),
        folder=str(stamp.cache_dir()),
    )
    if sys.argv[2] == "wait":  # wait for the build, then look again (at most once a second)
        limit = float(sys.argv[3]) if len(sys.argv) > 3 else 120.0
        rc = None if stamp._State.build is None else stamp._State.build.wait(limit)
        time.sleep(stamp.CHECK_INTERVAL + 0.05)
        out["switched"] = stamp.may_load()
        kernels("auto")
        out["loaded_after"] = bool(loads)
        out["build_rc"] = rc
    print(json.dumps(out))
    """
)


def _env(tmp_path: Path, **extra) -> dict[str, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), FAKE_BUILD_RUNS=str(tmp_path / "runs"))
    env.pop(stamp.ENV_VAR, None)  # (conftest turns the background build off for the suite)
    env.pop("SKICARVE_NUMBA", None)
    env.update(extra)
    return env


def _drive(tmp_path: Path, mode: str = "", **extra) -> tuple[dict, str]:
    p = subprocess.run(
        [sys.executable, "-c", DRIVER, FAKE_BUILD, mode],
        env=_env(tmp_path, **extra),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1]), p.stderr


def _runs(tmp_path: Path) -> int:
    f = tmp_path / "runs"
    return len(f.read_text().split()) if f.exists() else 0


def test_cold_cache_serves_numpy_builds_once_in_the_background_then_switches(tmp_path):
    """The first "auto" solve on an empty cache gives the numpy result without importing
    numba (so without compiling), starts the build, and logs that once; the same process
    switches when the stamp appears; a later process finds the cache ready and starts no
    build."""
    first, log = _drive(tmp_path, "wait")
    assert first["same"] and not first["loaded"] and not first["numba_imported"]
    assert first["started"] and not first["ready"]
    assert log.count("being built in the background") == 1
    assert first["switched"] and first["loaded_after"] and first["build_rc"] == 0
    folder = Path(first["folder"])
    assert folder.parent == tmp_path / "cache"
    assert (folder / stamp.STAMP).read_text().strip() == _key(tmp_path)
    assert _runs(tmp_path) == 1
    later, log = _drive(tmp_path)
    assert later["ready"] and later["loaded"] and not later["started"]
    assert "background" not in log and _runs(tmp_path) == 1


def _key(tmp_path: Path) -> str:
    code = "from skicarve.solvers._kernels import stamp; print(stamp.build_key())"
    return subprocess.run(
        [sys.executable, "-c", code], env=_env(tmp_path), capture_output=True, text=True, check=True
    ).stdout.strip()


def test_a_running_build_keeps_other_processes_from_starting_another(tmp_path):
    """While one build holds the lock, other processes serve the numpy code and start
    none: one build for three processes; when it stamps, a new process is ready."""
    release = tmp_path / "release"
    first = subprocess.Popen(
        [sys.executable, "-c", DRIVER, FAKE_BUILD, "wait"],
        env=_env(tmp_path, FAKE_BUILD_RELEASE=str(release)),
        stdout=subprocess.PIPE,
        text=True,
    )
    t = time.monotonic()
    while _runs(tmp_path) == 0 and time.monotonic() - t < 120:  # the build is running
        time.sleep(0.1)
    assert _runs(tmp_path) == 1
    for _ in range(2):
        other, _log = _drive(tmp_path, FAKE_BUILD_RELEASE=str(release))
        assert other["same"] and not other["loaded"] and not other["started"] and not other["ready"]
    release.touch()
    out, _ = first.communicate(timeout=120)
    assert json.loads(out.strip().splitlines()[-1])["switched"]
    assert _runs(tmp_path) == 1
    later, _ = _drive(tmp_path)
    assert later["ready"] and later["loaded"] and not later["started"]


def test_the_lock_of_a_dead_build_does_not_block(tmp_path):
    """A build killed while holding the lock (kill -9: no clean-up) leaves its lock file
    behind; the next process starts a build all the same (the lock is an flock, which
    the system releases with the process), and that build stamps the cache."""
    code = textwrap.dedent(
        """
        import fcntl, os, sys, time
        from skicarve.solvers._kernels import stamp
        d = stamp.cache_dir()
        fd = os.open(d / stamp.LOCK, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, b"12345 0\\n")
        print(d, flush=True)
        time.sleep(300)
        """
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code], env=_env(tmp_path), stdout=subprocess.PIPE, text=True
    )
    try:
        folder = Path(holder.stdout.readline().strip())
        blocked, _ = _drive(tmp_path)
        assert not blocked["loaded"] and not blocked["started"]  # a live holder blocks
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(30)
    assert (folder / stamp.LOCK).exists() and _runs(tmp_path) == 0
    after, _ = _drive(tmp_path, "wait")
    assert after["started"] and after["switched"] and _runs(tmp_path) == 1


def test_a_failed_build_is_not_repeated_and_warns(tmp_path):
    """A build that fails records it for this key: later processes keep the numpy code,
    say so once and start no build again."""
    first, _ = _drive(tmp_path, "wait", FAKE_BUILD_FAIL="1")
    assert first["started"] and not first["switched"] and first["build_rc"] == 1
    folder = Path(first["folder"])
    assert (folder / stamp.FAILED).exists() and not (folder / stamp.STAMP).exists()
    again, log = _drive(tmp_path)
    assert again["same"] and not again["loaded"] and not again["started"]
    assert log.count("background build of the compiled kernels failed") == 1
    assert _runs(tmp_path) == 1


def test_switched_off_auto_compiles_in_process(tmp_path):
    """SKICARVE_BACKGROUND_COMPILE=0: "auto" loads the kernels in its own process (as
    "numba" always does), no build is started."""
    out, log = _drive(tmp_path, **{stamp.ENV_VAR: "0"})
    assert out["loaded"] and not out["started"]
    assert _runs(tmp_path) == 0 and "background" not in log


def test_without_a_writable_cache_auto_runs_numpy_and_numba_still_compiles(monkeypatch, caplog):
    from skicarve.solvers import backend

    monkeypatch.delenv(stamp.ENV_VAR, raising=False)
    monkeypatch.setattr(stamp, "cache_dir", lambda: None)
    monkeypatch.setattr(stamp._State, "ready", False)
    monkeypatch.setattr(stamp._State, "next_check", 0.0)
    monkeypatch.setattr(stamp._State, "said", set())
    with caplog.at_level("WARNING", logger="skicarve.solvers._kernels.stamp"):
        assert backend.kernels("auto") is None
        assert backend.kernels("auto") is None
    assert caplog.text.count("numba cannot cache the compiled kernels here") == 1
    assert backend.kernels("numba") is not None
    assert stamp.mark_ready() is None


def test_an_edited_kernel_source_clears_the_cache_of_every_module_that_inlines_it(tmp_path, monkeypatch):
    """numba checks only a kernel's own file; the key of a module covers the sources it
    imports from: after an edit of groove_section.py the groove assembly's cache (which
    inlines groove_section) is deleted, the FE assembly's (which does not) is kept."""
    src = tmp_path / "_kernels"
    shutil.copytree(Path(stamp.__file__).parent, src, ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    monkeypatch.setattr(stamp, "_KERNEL_DIR", str(src))
    monkeypatch.setattr(stamp, "cache_dir", lambda: cache)
    cache.mkdir()
    stamp.module_keys.cache_clear()
    try:
        assert stamp.clear_stale()  # (no record yet: every module)
        before = stamp.module_keys()
        files = [
            cache / f"{m}.f-10.py311.{ext}"
            for m in ("groove_assembly", "assembly", "groove_section")
            for ext in ("nbi", "1.nbc")
        ]
        for f in files:
            f.write_bytes(b"x")
        assert stamp.clear_stale() == []  # nothing changed
        with open(src / "groove_section.py", "a") as fh:
            fh.write("\n# edited\n")
        stamp.module_keys.cache_clear()
        changed = stamp.clear_stale()
        after = stamp.module_keys()
    finally:
        stamp.module_keys.cache_clear()
    assert {"groove_section", "groove_assembly", "groove", "rk45_groove"} <= set(changed)
    assert "assembly" not in changed and after["assembly"] == before["assembly"]
    assert not any(f.exists() for f in files if not f.name.startswith("assembly."))
    assert all(f.exists() for f in files if f.name.startswith("assembly."))


@pytest.mark.skipif(
    os.environ.get("SKICARVE_TEST_BACKGROUND_BUILD") != "1",
    reason="compiles every kernel into an empty cache (minutes): SKICARVE_TEST_BACKGROUND_BUILD=1",
)
def test_real_background_build_end_to_end(tmp_path):
    """The real build (python -m skicarve.analyses.warm_up --background) on an empty
    cache: the first process answers with numpy, the build stamps the cache, and a later
    process loads every kernel from the cache (its first solve compiles nothing)."""
    code = DRIVER.replace('stamp.BUILD_COMMAND[:] = [sys.executable, "-c", sys.argv[1]]', "").replace(
        "_kernels.load = functools.cache(lambda: loads.append(1))", "_kernels.load = _kernels.load"
    )
    env = _env(tmp_path)
    p = subprocess.run(
        [sys.executable, "-c", code, "", "wait", "1800"],
        env=env,
        capture_output=True,
        text=True,
        timeout=2000,
    )
    assert p.returncode == 0, p.stderr
    first = json.loads(p.stdout.strip().splitlines()[-1])
    assert first["same"] and not first["numba_imported"] and first["started"]
    assert first["build_rc"] == 0 and first["switched"]
    folder = Path(first["folder"])
    assert (folder / stamp.STAMP).exists(), (folder / stamp.LOG).read_text()
    check = textwrap.dedent(
        """
        import gc, json, skicarve as sc
        from numba.core.registry import CPUDispatcher
        from skicarve.solvers.backend import kernels
        A = sc.builtin_ski("A")
        assert kernels("auto") is not None
        sc.carved_turn(A, mass=80, speed=9, slope_deg=20, traverse_deg=90)
        sc.equilibrium(A, sc.LinearSnow(1e7), Fz=1000.0, edging_angle_deg=40.0, method="multiple-shooting")
        sc.equilibrium(A, sc.GrooveSnow(1e8), Fz=1000.0, edging_angle_deg=40.0)
        ds = [d for d in gc.get_objects() if isinstance(d, CPUDispatcher)]
        print(json.dumps(dict(hits=sum(sum(d._cache_hits.values()) for d in ds),
                              misses=[d.__name__ for d in ds if sum(d._cache_misses.values())])))
        """
    )
    out = subprocess.run([sys.executable, "-c", check], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert seen["hits"] > 10 and seen["misses"] == []  # every kernel from the cache


def test_warm_up_command_builds_and_stamps_or_says_why_not(monkeypatch, capsys):
    """``skicarve warm-up``: exit 0 with every kernel compiled (or loaded) and the cache
    stamped; exit 2 with one line where there is nothing to build."""
    from skicarve import cli

    monkeypatch.setenv("SKICARVE_NUMBA", "0")
    assert cli.main(["warm-up"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "warm-up" in err and "SKICARVE_NUMBA=0" in err
    monkeypatch.delenv("SKICARVE_NUMBA")
    assert cli.main(["warm-up"]) == 0
    out = capsys.readouterr().out
    assert "compiled kernels ready in" in out and "groove" in out
    assert stamp.is_ready()
