"""The joint-space formulation of the posture NLP: the paper's baseline (eq. 9-15), on the same robot, tasks,
contact model, IPOPT runner and `Solution` JSON as the vector model (`solvers.vector`).

* `solvers.joint.coordinates`: q ∈ R^22 and its forward kinematics (base orientation parameterisation);
* `solvers.joint.nlp`: the NLP (`build_joint_nlp`);
* `solvers.joint.initial`: random starts matched to the vector model's;
* `solvers.joint.state`: a solver vector → SI statics; `solvers.joint.problem`: `JointPostureProblem`.
"""
