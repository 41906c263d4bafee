"""``skicarve warm-up``: compile the kernels into numba's cache ahead of their first use.

Without it the first process that asks for the compiled kernels (``backend="auto"``)
starts their build in the background and runs the numpy code meanwhile
(:mod:`skicarve.solvers._kernels.stamp`); this command builds them in the foreground,
after an install or in a container image, and waits for a build that is running already
instead of compiling twice. Exit 0 when the kernels are ready, 2 when there is nothing to
build (numba not installed, ``SKICARVE_NUMBA=0``, no writable cache folder), 1 when they
failed to build (the reason on stderr).
"""

from __future__ import annotations

import importlib.util
import os

from .._errors import InputError
from ._common import EXIT_OK, stderr_line


def register(sub) -> None:
    p = sub.add_parser(
        "warm-up",
        help="compile the compiled kernels into numba's cache now (once per installation)",
        description="Compile every compiled kernel (numba) into numba's cache and stamp it, so "
        "that no later command waits for a compilation or runs the numpy code while the kernels "
        "are built in the background. About two minutes of CPU time; loading them afterwards "
        "takes about 1.5 s. Waits for a background build that is running instead of compiling twice.",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from ..solvers._kernels import stamp

    if importlib.util.find_spec("numba") is None:
        raise InputError(
            "warm-up", "numba is not installed (pip install 'skicarve[fast]'): nothing to compile"
        )
    if os.environ.get("SKICARVE_NUMBA", "").strip() == "0":
        raise InputError("warm-up", "SKICARVE_NUMBA=0 turns the compiled kernels off: nothing to compile")
    folder = stamp.cache_dir()
    if folder is None:
        raise InputError(
            "warm-up", "numba cannot cache the kernels here (no writable folder): set NUMBA_CACHE_DIR"
        )
    if stamp.is_ready(folder):
        print(f"the compiled kernels are ready in {folder} (loading them checks the cache)")
    else:
        stderr_line(
            f"compiling the kernels into {folder} (about two minutes of CPU, once per installation) ..."
        )
    from ..analyses.warm_up import STEPS, warm_up
    from ..builtin import builtin_ski

    times: dict[str, float] = {}

    def build() -> bool:
        times.update(warm_up(builtin_ski("A")))
        return len(times) == len(STEPS)

    rc = stamp.run_build(build, wait=True)
    if rc != 0:
        stderr_line(
            "skicarve: error: the compiled kernels failed to build (the reason above; -v for the build's log)"
        )
        return 1
    cpu = ", ".join(f"{k} {v:.1f} s" for k, v in times.items())
    print(f"compiled kernels ready in {folder} (CPU: {cpu})")
    return EXIT_OK
