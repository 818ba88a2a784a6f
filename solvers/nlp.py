"""Compatibility shim: the vector-based NLP lives in `solvers.vector.nlp`, the contact model in
`solvers.contact_model` and the objective weights in `solvers.objective`. Every name importable from here before
the split still is."""

from __future__ import annotations

from solvers.contact_model import TORSION_FRACTION, FrictionModel, cop_half_width, friction_factor, torsion_coefficient
from solvers.objective import ObjectiveWeights, Variant
from solvers.robot import UP
from solvers.vector.nlp import UNIT_BLOCKS, PostureNLP, build_posture_nlp, parameter_vector

__all__ = [
    "TORSION_FRACTION",
    "UNIT_BLOCKS",
    "UP",
    "FrictionModel",
    "ObjectiveWeights",
    "PostureNLP",
    "Variant",
    "build_posture_nlp",
    "cop_half_width",
    "friction_factor",
    "parameter_vector",
    "torsion_coefficient",
]
