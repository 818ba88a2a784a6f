"""The base every posture formulation builds on (`solvers.vector`, `solvers.joint`).

* `solvers.nlp.layout`: named blocks of a flat vector (`BlockLayout`);
* `solvers.nlp.contact_model`: friction pyramid, CoP square, twist bound;
* `solvers.nlp.objective`: the objective weights of eq. 8 (`ObjectiveWeights`) and the variants;
* `solvers.nlp.statics_terms`: task, contact, joint-moment and equilibrium terms, shared by the formulations.
"""
