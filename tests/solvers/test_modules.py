"""The module layout: old import paths still work, and no submodule shadows a public name of `solvers`."""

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


def test_old_import_paths_are_the_new_objects():
    from solvers import assembly, contact_model, ipopt, nlp, problem
    from solvers.initial import random_initial_guess, vector_from_solution
    from solvers.vector import initial as vector_initial
    from solvers.vector import nlp as vector_nlp

    assert nlp.build_posture_nlp is vector_nlp.build_posture_nlp
    assert nlp.friction_factor is contact_model.friction_factor
    assert nlp.torsion_coefficient is contact_model.torsion_coefficient
    assert random_initial_guess is vector_initial.random_initial_guess
    assert vector_from_solution is vector_initial.vector_from_solution
    assert problem.DEFAULT_IPOPT is ipopt.DEFAULT_IPOPT and problem.nlp_layout is ipopt.nlp_layout
    assert callable(assembly.assemble_solution)
