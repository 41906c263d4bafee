from contextlib import contextmanager

import numpy as np
import pytest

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


#: Dask's timeouts for a 2-core machine shared with other work: starting a worker process
#: (numpy, scipy, numba, skicarve) can take tens of seconds there.
SLOW_MACHINE = {
    "distributed.comm.timeouts.connect": "180s",
    "distributed.comm.timeouts.tcp": "180s",
    "distributed.deploy.lost-worker-timeout": "180s",
}


@contextmanager
def local_cluster_client(n_workers=2):
    """A Dask client on a LocalCluster of ``n_workers`` single-threaded worker processes,
    with the generous timeouts of :data:`SLOW_MACHINE` (the ``cluster`` tests' fixtures);
    skips the test where the ``sweep`` extra (distributed) is not installed."""
    distributed = pytest.importorskip("distributed")
    import dask

    with (
        dask.config.set(SLOW_MACHINE),
        distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            death_timeout=120,
        ) as cluster,
        distributed.Client(cluster, timeout="120s") as c,
    ):
        c.wait_for_workers(n_workers, timeout=120)
        yield c


def run_cli(capsys, *args):
    """``(exit code, stdout, stderr)`` of ``skicarve ARGS`` run in this process."""
    from skicarve.cli import main

    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc, err, *words):
    """A bad-input refusal: exit 2 and one ``skicarve: error:`` line holding every word."""
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("skicarve: error: "), err
    for w in words:
        assert w in err, (w, err)
