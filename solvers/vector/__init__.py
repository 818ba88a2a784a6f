"""The vector-based (molecule-inspired) formulation of the posture NLP (paper Sec. III).

* `solvers.vector.nlp`: the NLP, built in CasADi SX (`build_posture_nlp`, `PostureNLP`, `parameter_vector`);
* `solvers.vector.initial`: random starts and starts from a previous `Solution`;
* `solvers.vector.state`: a solver vector → the SI posture, forces and torques (`solvers.assembly.StaticState`).

Shared with other formulations: the contact model (`solvers.nlp.contact_model`), the objective weights
(`solvers.nlp.objective`), the IPOPT runner (`solvers.ipopt`) and the `Solution` assembly (`solvers.assembly`).
"""
