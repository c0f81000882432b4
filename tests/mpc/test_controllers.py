"""Controller registry: lookup, CLI help, and what each record says the closed loop does."""

from __future__ import annotations

import numpy as np
import pytest

from drmpc_verify import preset
from drmpc_verify.errors import OptionError
from drmpc_verify.mpc import CONTROLLERS
from drmpc_verify.mpc.controllers import controller, controller_names, controllers_help
from drmpc_verify.sim import simulate


def test_names_and_unknown_name():
    assert controller_names() == ["drmpc", "nominal", "robust", "minmax"]
    assert CONTROLLERS == tuple(controller_names())
    with pytest.raises(OptionError, match=r"'lqr'.*\['drmpc', 'nominal', 'robust', 'minmax'\]"):
        controller("lqr")


def test_only_drmpc_compensates_and_only_minmax_is_not_a_chain():
    assert [c for c in controller_names() if controller(c).compensates] == ["drmpc"]
    assert [c for c in controller_names() if not controller(c).chain] == ["minmax"]
    assert [c for c in controller_names() if controller(c).problem1] == ["drmpc", "nominal"]


def test_help_names_every_controller_once_and_marks_the_default():
    h = controllers_help()
    for name in controller_names():
        assert h.count(f"{name} (") == 1
    assert h.startswith("drmpc (") and h.count("default") == 1


@pytest.mark.parametrize("name", ["drmpc", "nominal", "robust"])
def test_applied_input_follows_the_record(name):
    sc = preset("paper-dob14")
    res = simulate(sc, controller=name, duration=4 * sc.horizon.delta, varrho=0.0042, eps=0.0593)
    ctl = controller(name)
    expected = res.u_star.copy()
    if ctl.compensates:  # (30): u = u* - [dhat_v(t_k), 0]
        expected[:, 0] -= res.dhat[:-1]
    np.testing.assert_array_equal(res.u_applied, expected)
    assert np.any(res.dhat[1:-1] != 0.0)  # the estimate moved, so the test can tell


def test_simulate_help_lists_the_registered_controllers_as_the_registry_says():
    from drmpc_verify.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    simulate = sub.choices["simulate"]
    opt = next(a for a in simulate._actions if "--controller" in a.option_strings)
    # the CLI keeps the text literal (no mpc import at start-up); it must say what the registry says
    assert " ".join(opt.help.split()) == controllers_help()
    assert opt.default == controller_names()[0]


def test_the_controller_registry_refuses_a_second_entry_and_names_the_choices():
    from drmpc_verify.mpc.controllers import Controller, register

    drmpc = controller("drmpc")
    with pytest.raises(ValueError, match="controller 'drmpc' is already registered"):
        register(Controller(**{**{f: getattr(drmpc, f) for f in drmpc.__slots__}, "help": "x"}))
    assert controller("drmpc") is drmpc
    with pytest.raises(OptionError) as info:
        controller(["not", "hashable"], option="--controller")
    assert info.value.option == "--controller"
    assert info.value.allowed == controller_names() == ["drmpc", "nominal", "robust", "minmax"]
