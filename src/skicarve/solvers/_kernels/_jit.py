"""The numba decorator of the kernels; importing this module imports numba.

Only :func:`skicarve.solvers._kernels.load` imports the kernel modules (and so this
one), on the first call that asks for the compiled backend.
"""

import numba

#: Compiled on first use and cached next to the sources (``cache=True``): only the first
#: run of a new installation pays the compilation (about 10 s).
jit = numba.njit(cache=True, fastmath=False, nogil=True)
