"""The solver registry (:mod:`drmpc_verify.mpc.solvers`): one source for the names the OCP,
the closed loop, the CLI and campaigns accept; unknown names are refused with the list."""

from __future__ import annotations

import pytest

from drmpc_verify.errors import OptionError
from drmpc_verify.mpc.solvers import SolverBackend, get_solver, register_solver, solver_names
from drmpc_verify.mpc.solvers import registry as R


def test_every_consumer_offers_the_registry_names():
    from drmpc_verify.campaign.engine import SOLVERS as campaign_solvers
    from drmpc_verify.mpc import SOLVERS

    names = solver_names()
    assert names == ("fast", "ipopt", "fatrop", "sqp", "riccati", "ssn")
    assert SOLVERS == names and campaign_solvers == names
    for n in names:
        b = get_solver(n)
        assert isinstance(b, SolverBackend) and b.name == n and b.description


@pytest.mark.parametrize("bad", ["IPOPT", "", None, 3])
def test_unknown_solver_is_an_option_error_listing_the_choices(bad):
    with pytest.raises(OptionError, match="expected one of") as ei:
        get_solver(bad)
    assert all(n in str(ei.value) for n in solver_names())


def test_simulate_and_build_ocp_refuse_an_unknown_solver_before_building():
    from drmpc_verify.mpc import build_ocp
    from drmpc_verify.scenario import preset
    from drmpc_verify.sim import simulate

    sc = preset("paper-dob14")
    with pytest.raises(OptionError, match="solver"):
        build_ocp(sc, solver="hpipm")
    with pytest.raises(OptionError, match="solver"):
        simulate(sc, solver="hpipm", duration=0.05)


def test_a_registered_backend_is_offered():
    class Dummy(SolverBackend):
        name = "dummy-test"
        description = "test only"

    try:
        register_solver(Dummy())
        assert solver_names()[-1] == "dummy-test"
        assert get_solver("dummy-test").description == "test only"
        with pytest.raises(ValueError, match="already registered"):

            class Other(SolverBackend):
                name = "dummy-test"

            register_solver(Other())
    finally:
        R._BACKENDS.remove("dummy-test")
    assert "dummy-test" not in solver_names()


def test_cached_only_compilation_never_runs_the_compiler(tmp_path, monkeypatch):
    """``compile_function(enable="cached-only")`` loads a cached shared object or returns the
    CasADi function itself; the same numbers either way."""
    ca = pytest.importorskip("casadi")
    from drmpc_verify.mpc.compile import CACHED_ONLY, compile_function, compile_policy

    monkeypatch.setenv("DRMPC_VERIFY_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 2)
    f = ca.Function("perf_policy_test", [x], [ca.sin(x[0]) * x[1] + ca.exp(x[1])])
    g, how = compile_function(f, enable=CACHED_ONLY)
    assert how == "not cached" and g is f
    if compile_function(f, enable=True)[1] != "compiled":
        pytest.skip("no C compiler")
    g, how = compile_function(f, enable=CACHED_ONLY)
    assert how == "cached"
    assert float(g([0.3, -1.2])) == float(f([0.3, -1.2]))
    assert compile_policy(1200) is True and compile_policy(40) == CACHED_ONLY
    with pytest.raises(ValueError, match="enable"):
        compile_function(f, enable="yes")


def test_short_run_uses_the_vm_and_gives_the_compiled_numbers(tmp_path, monkeypatch):
    pytest.importorskip("casadi")
    from drmpc_verify.scenario import preset
    from drmpc_verify.sim import simulate

    sc = preset("paper-dob14")
    ref = simulate(sc, varrho=0.0083, duration=0.5, ocp_options={"compile": True})
    monkeypatch.setenv("DRMPC_VERIFY_CACHE", str(tmp_path))  # an empty cache
    vm = simulate(sc, varrho=0.0083, duration=0.5)
    assert "not cached" in vm.metadata["ocp"]["compiled"]
    assert vm.metadata["plant"]["compiled"] == "not cached"
    assert not any(tmp_path.rglob("*.so"))
    assert abs(vm.u_star - ref.u_star).max() < 1e-12
    assert abs(vm.xi_f - ref.xi_f).max() < 1e-12
