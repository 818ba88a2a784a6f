"""The module layout: no submodule shadows a public name of `solvers`."""

import importlib
import pkgutil
import types

import solvers


def test_no_submodule_shadows_a_public_name():
    # importing a submodule sets it as an attribute of its package; `solvers.contact` (a function) must survive
    for info in pkgutil.walk_packages(solvers.__path__, "solvers."):
        importlib.import_module(info.name)
    shadowed = [name for name in solvers.__all__ if isinstance(getattr(solvers, name), types.ModuleType)]
    assert shadowed == []
    from solvers import contact

    assert callable(contact)
