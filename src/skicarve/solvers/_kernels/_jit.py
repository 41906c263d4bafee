"""The numba decorator of the kernels; importing this module imports numba.

Only :func:`skicarve.solvers._kernels.load` imports the kernel modules (and so this
one), on the first call that asks for the compiled backend.
"""

import logging
from typing import Literal

import numba

logger = logging.getLogger(__name__)

_warned: list[str] = []


def jit(fn=None, *, inline: Literal["never", "always"] = "never"):
    """``numba.njit`` of a kernel, compiled on first use and cached (``cache=True``): only
    the first run of a new installation pays the compilation (about 50 s for all the
    kernels; ``backend="auto"`` builds them in the background, :mod:`.stamp`). numba
    keeps the cache next to the sources, or, where they are read-only (a system
    site-packages), in the user's cache folder (``~/.cache/numba``, or
    ``NUMBA_CACHE_DIR``). Where neither can be written numba refuses ``cache=True``; the
    kernel is then compiled in every process instead, with one warning.

    ``@jit(inline="always")`` inlines a helper into its callers in numba's own IR, so its
    flag arguments fold to constants there (the element helpers of the assembly: 14 %
    faster than LLVM's call).
    """
    if fn is None:
        return lambda f: jit(f, inline=inline)
    try:
        return numba.njit(fn, cache=True, inline=inline, fastmath=False, nogil=True)
    except RuntimeError as exc:  # "cannot cache function ...: no locator available"
        if not _warned:
            _warned.append(str(exc))
            logger.warning(
                "numba cannot cache the compiled kernels (%s); they are compiled in every "
                "process (set NUMBA_CACHE_DIR to a writable folder to cache them)",
                exc,
            )
        return numba.njit(fn, cache=False, inline=inline, fastmath=False, nogil=True)
