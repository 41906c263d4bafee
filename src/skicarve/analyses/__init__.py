"""The analysis layer: the equilibrium (orchestration, post-processing, result), the carved
turn, carving limits, stiffness from a layup and from a bending test."""
