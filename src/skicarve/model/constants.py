"""Physical constants and package-wide defaults (SI units)."""

#: Gravitational acceleration [m/s²] (the paper's g).
GRAVITY = 9.81

#: Default snow stiffness k [N/m³]: "rather soft" piste snow, the calibrated value of
#: the paper reproduction (see ``skicarve.paper.skis.PAPER_K`` and ``scripts/calibrate_paper.py``).
DEFAULT_SNOW_STIFFNESS = 1.2e7

#: Default half-length b [m] of the boot region over which the skier's loads act
#: (the paper's -0.15 <= x <= 0.15).
DEFAULT_BOOT_HALF_LENGTH = 0.15
