"""The solver layer: the discretisation of a ski on a mesh, the Galerkin FE solver and the
shooting solvers; :mod:`.backend` picks the compiled kernels (:mod:`._kernels`) or the
numpy code per call."""
