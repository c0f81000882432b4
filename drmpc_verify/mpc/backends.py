"""CasADi ``nlpsol`` configurations used by :class:`drmpc_verify.mpc.ocp.OCP`.

Every configuration is explicit here so that a report can quote it.

* every IPOPT configuration but ``ipopt_warm`` has ``bound_relax_factor = 0`` (no
  relaxation of the constraint bounds, so reported optima are feasible up to round-off;
  IPOPT's default relaxes them by ``1e-8``).
* ``ipopt_cold``: IPOPT (MUMPS), ``tol = 1e-10``, adaptive barrier update; used for
  every cold solve (no previous optimum, e.g. at ``t_0``) except with ``solver="fatrop"``,
  and for the ``"fast"`` solver's fallback (from the shifted primal guess).
* ``ipopt_warm``: the *plain warm-started IPOPT* of the solver comparison (the
  configuration measured in ``NOTES.md``): primal and dual warm start
  (``warm_start_init_point``, bound pushes ``1e-9``), ``mu_init = 1e-4``, adaptive
  ``mu``, IPOPT's defaults otherwise (``tol = 1e-8``).
* ``fallback`` (``make_ipopt(kind="fallback")``): the warm configuration with
  ``tol = 1e-10`` and no bound relaxation (available; the ``"fast"`` solver falls back
  on the ``ipopt_cold`` instance to save building a second IPOPT).
* ``ipopt_tight``: ``tol = 1e-12`` (``acceptable_tol`` likewise), the reference in
  differential tests and in the benchmark.
* ``fatrop``: fatrop with automatic OCP structure detection (stage-wise variables,
  gap rows ``x_{j+1} - F``), ``tol = 1e-6`` (measured here: fatrop 1.1.8 stalls short of
  ``1e-8`` on Problem 1 at ``t_0`` and stops after 169 iterations unconverged; at ``1e-6``
  it converges in 34), primal and dual warm start.
* ``sqp``: CasADi ``sqpmethod`` (exact Hessian, line search) with the structure-
  exploiting QP solver ``hpipm`` (gap rows ``F - x_{j+1}``), ``tol_pr = tol_du = 1e-9``,
  hpipm residual tolerances ``1e-11`` (chain problems only).

All use SX expressions with ``expand``; no configuration raises on failure:
callers read ``stats()["success"]``, ``return_status``, ``iter_count`` and
``t_wall_total`` after every call.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import Any

__all__ = ["quiet_stdout", "make_ipopt", "make_fatrop", "make_sqp"]


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence C-level stdout (banners, hpipm's structure print) for the duration."""
    try:
        sys.stdout.flush()
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
    finally:
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        os.dup2(saved, fd)
        os.close(saved)


_COMMON = {"expand": True, "print_time": False, "record_time": True}


def make_ipopt(
    nlp: dict[str, Any],
    kind: str,
    *,
    tol: float | None = None,
    exact_bounds: bool | None = None,
    name: str = "ipopt",
) -> Any:
    import casadi as ca

    opts: dict[str, Any] = dict(_COMMON)
    opts.update({"ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 1000})
    if exact_bounds if exact_bounds is not None else kind != "warm":
        # IPOPT must not relax the constraint bounds (by default it relaxes them by 1e-8,
        # which shows as margins of -1e-8 on active rows of (26))
        opts["ipopt.bound_relax_factor"] = 0.0
    if kind == "cold":
        opts.update({"ipopt.tol": 1e-10 if tol is None else tol, "ipopt.mu_strategy": "adaptive"})
    elif kind in ("warm", "fallback"):
        opts.update(
            {
                "ipopt.tol": (1e-8 if kind == "warm" else 1e-10) if tol is None else tol,
                "ipopt.warm_start_init_point": "yes",
                "ipopt.mu_strategy": "adaptive",
                "ipopt.mu_init": 1e-4,
                "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9,
                "ipopt.warm_start_slack_bound_push": 1e-9,
            }
        )
    elif kind == "tight":
        t = 1e-12 if tol is None else tol
        opts.update(
            {
                "ipopt.tol": t,
                "ipopt.acceptable_tol": t,
                "ipopt.mu_strategy": "adaptive",
                "ipopt.max_iter": 3000,
            }
        )
    else:
        raise ValueError(kind)
    return ca.nlpsol(name, "ipopt", nlp, opts)


def make_fatrop(
    nlp: dict[str, Any],
    equality: list[bool],
    *,
    structured: bool = True,
    tol: float = 1e-6,
    name: str = "fatrop",
) -> Any:
    import casadi as ca

    opts: dict[str, Any] = dict(_COMMON)
    opts.update({"fatrop.print_level": 0, "fatrop.tol": tol, "fatrop.max_iter": 1000})
    if structured:
        opts.update({"structure_detection": "auto", "equality": equality})
    with quiet_stdout():
        return ca.nlpsol(name, "fatrop", nlp, opts)


def make_sqp(nlp: dict[str, Any], *, structured: bool = True, name: str = "sqp") -> Any:
    import casadi as ca

    opts: dict[str, Any] = dict(_COMMON)
    opts.update(
        {
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "tol_pr": 1e-9,
            "tol_du": 1e-9,
            "max_iter": 100,
        }
    )
    if structured:
        opts.update(
            {
                "qpsol": "hpipm",
                "qpsol_options": {
                    "error_on_fail": False,
                    "hpipm": {
                        "mode": "robust",
                        "res_g_max": 1e-11,
                        "res_b_max": 1e-11,
                        "res_d_max": 1e-11,
                        "res_m_max": 1e-11,
                        "iter_max": 100,
                    },
                },
            }
        )
    else:
        opts.update(
            {
                "qpsol": "qrqp",
                "qpsol_options": {
                    "print_iter": False,
                    "print_header": False,
                    "error_on_fail": False,
                },
            }
        )
    with quiet_stdout():
        return ca.nlpsol(name, "sqpmethod", nlp, opts)
