"""Tolerances used by the tests, in one place; every numerical assertion passes one explicitly."""

#: float round-off of closed-form expressions (relative)
RTOL_FLOAT = 1e-12
#: agreement of two independent float computations of the same quantity (relative)
RTOL_CROSS = 1e-9
#: 50-digit mpmath evaluation
MP_DPS = 50
#: integrator cross-checks (absolute, on states of size ~1)
ATOL_ODE = 1e-8
