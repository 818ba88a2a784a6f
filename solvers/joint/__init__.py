"""The joint-space formulation of the posture NLP: the paper's baseline (eq. 9-15), on the same robot, tasks,
contact model, IPOPT runner and `Solution` JSON as the vector model (`solvers.vector`).

* `solvers.joint.coordinates`: q ∈ R^22 and its forward kinematics (base orientation parameterisation);
* `solvers.joint.nlp`: the parameterisation (`JointPosture`) and its NLP builder (`build_joint_nlp`), joint
  limits as bounds on q (variants I/III);
* `solvers.joint.initial`: random starts matched to the vector model's, a solution → q, starts put into the ranges;
* `solvers.joint.state`: a solver vector → SI statics;
* `solvers.joint.formulation`: `JOINT`, the above as one `solvers.nlp.formulation.Formulation`;
* `solvers.joint.problem`: `JointPostureProblem`, i.e. `PostureProblem(..., model="joint")`.
"""
