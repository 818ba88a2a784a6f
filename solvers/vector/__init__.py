"""The vector-based (molecule-inspired) formulation of the posture NLP (paper Sec. III).

* `solvers.vector.nlp`: the parameterisation (`VectorPosture`) and its NLP builder (`build_posture_nlp`);
* `solvers.vector.initial`: random starts and starts from a previous `Solution`;
* `solvers.vector.state`: a solver vector → the SI posture, forces and torques (`solvers.assembly.StaticState`);
* `solvers.vector.formulation`: `VECTOR`, the above as one `solvers.nlp.formulation.Formulation`.

Shared with the joint-space formulation: the NLP base (`solvers.nlp`: `PostureNLP`, contact model, objective,
statics terms), the IPOPT runner (`solvers.ipopt`), the starts (`solvers.starts`) and the `Solution` assembly
(`solvers.assembly`).
"""
