"""The solver layer: the discretisation of a ski on a mesh, the Galerkin FE solver and the
shooting solvers (the compiled kernels they call are in :mod:`skicarve._kernels`)."""
