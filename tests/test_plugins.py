"""Entry-point discovery: built-ins and plugins alike, and robustness to broken plugins."""

from __future__ import annotations

import warnings
from importlib.metadata import EntryPoint

import pytest

import meshfree.plugins as plugins
from meshfree.kernels import CubicSpline, Kernel


@pytest.fixture
def fake_entry_points(monkeypatch):
    """Replace the installed entry points of one group by a given list."""

    def install(entries):
        def fake(group):
            return [e for e in entries if e.group == group]

        monkeypatch.setattr(plugins, "entry_points", fake)
        plugins.refresh()

    yield install
    plugins.refresh()


def _entry(name, value, group="meshfree.kernels"):
    return EntryPoint(name=name, value=value, group=group)


def test_builtins_register_through_the_entry_points():
    kernels = plugins.registrations("kernel")
    for name in ("revised_gaussian", "cubic_spline", "quintic_spline", "wendland_c2", "wendland_c4"):
        assert kernels[name].distribution == "meshfree"
    assert set(plugins.available("basis")) >= {"msph", "cspm", "sph"}
    assert plugins.registrations("material")["ideal_gas"].distribution == "meshfree"


def test_the_example_plugin_is_installed_and_used_by_name():
    """plugins/meshfree-wendland-c6 is installed by .ci/run (pip install ./plugins/...)."""
    entry = plugins.registrations("kernel").get("wendland_c6")
    assert entry is not None, "install the example plugin: pip install ./plugins/meshfree-wendland-c6"
    assert entry.distribution == "meshfree-wendland-c6"
    kernel = plugins.lookup("kernel", "wendland_c6")()
    assert isinstance(kernel, Kernel)


def test_broken_duplicate_and_wrong_type_plugins_warn_and_are_skipped(fake_entry_points):
    fake_entry_points(
        [
            _entry("cubic_spline", "meshfree.kernels:CubicSpline"),
            _entry("cubic_spline", "meshfree.kernels:QuinticSpline"),
            _entry("broken", "no_such_module_anywhere:Kernel"),
            _entry("not_a_kernel", "meshfree.basis:MSPH"),
            _entry("abstract", "meshfree.kernels:Kernel"),
        ]
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = plugins.available("kernel")
    assert found == {"cubic_spline": CubicSpline}
    messages = " | ".join(str(w.message) for w in caught)
    assert "'cubic_spline' is registered twice" in messages
    assert "'broken' from unknown failed to load" in messages
    assert "'not_a_kernel' from unknown is not a concrete Kernel" in messages
    assert "'abstract' from unknown is not a concrete Kernel" in messages
    assert all(issubclass(w.category, RuntimeWarning) for w in caught)


def test_unknown_name_lists_what_is_installed(fake_entry_points):
    fake_entry_points([_entry("cubic_spline", "meshfree.kernels:CubicSpline")])
    with pytest.raises(ValueError, match="no kernel named 'gauss'; installed: cubic_spline"):
        plugins.lookup("kernel", "gauss")


def test_unknown_kind_is_named():
    with pytest.raises(ValueError, match=r"unknown component kind 'solver'; expected one of \['basis', 'boundary', 'eos', 'failure', 'flow_stress', 'formulation', 'geometry', 'integrator', 'kernel', 'material', 'smoother', 'tangential_law', 'time_step', 'viscosity'\]"):
        plugins.available("solver")


def test_every_kind_a_user_names_is_registered_with_its_package():
    from meshfree.plugins import GROUPS, registrations

    assert {"kernel", "basis", "material", "eos", "boundary", "smoother", "viscosity", "formulation"} <= set(GROUPS)
    expected = {"boundary": {"symmetry_axis", "traction_free", "rigid_anvil", "penalty_anvil"},
                "smoother": {"conservative_smoothing"}, "viscosity": {"compression", "monaghan"},
                "formulation": {"updated_lagrangian", "total_lagrangian", "variational_solid"}}
    for kind, names in expected.items():
        found = registrations(kind)
        assert names <= set(found), kind
        assert all(found[name].distribution == "meshfree" for name in names)


def test_a_plugin_kernel_chosen_on_the_command_line_runs_noh(tmp_path):
    import json

    from meshfree.cli import main

    assert main(["noh", "--kernel", "wendland_c6", "--particles", "200", "--end-time", "0.3", "--quiet",
                 "--output", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["kernel"] == "WendlandC6" and summary["status"] == "finished"
    assert abs(summary["shock_radius"] - 0.1) < 0.02  # the exact shock is at t / 3


def test_the_command_line_choices_are_the_registered_names():
    from meshfree.cli import build_parser
    from meshfree.plugins import available

    parser = build_parser()
    commands = next(action for action in parser._actions if action.dest == "command").choices
    noh_options = {action.dest: action for action in commands["noh"]._actions}
    assert list(noh_options["kernel"].choices) == sorted(available("kernel"))
    assert list(noh_options["basis"].choices) == sorted(available("basis"))
    assert list(noh_options["viscosity"].choices) == sorted(available("viscosity")) + ["none"]


def _every_registration():
    from meshfree.plugins import GROUPS, registrations

    return [pytest.param(entry, id=f"{kind}:{name}") for kind in sorted(GROUPS)
            for name, entry in sorted(registrations(kind).items())]


@pytest.mark.parametrize("entry", _every_registration())
def test_every_installed_component_is_a_frozen_value_object_of_its_kind(entry):
    """The contract of every registered component, plugins included: a concrete subclass of
    its kind's base, an attrs class whose instances cannot be changed, with a docstring."""
    import inspect

    import attrs

    from meshfree.plugins import _base_class

    cls = entry.component
    assert issubclass(cls, _base_class(entry.kind)) and not inspect.isabstract(cls)
    assert attrs.has(cls) and cls.__setattr__ is not object.__setattr__
    assert getattr(cls.__setattr__, "__name__", "") == "_frozen_setattrs"
    assert (cls.__doc__ or "").strip(), f"{cls.__name__} has no docstring"
