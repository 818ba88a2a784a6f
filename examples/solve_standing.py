"""Solve the standing task with variant III from a random start and save the posture (JSON + PNG)."""

from eval.plot import plot_posture
from solvers import PostureProblem, canonical_task, coman

problem = PostureProblem(coman(), canonical_task("standing"), variant="III")
sol = problem.solve(init="random", seed=0)
print(sol.status, f"objective {sol.objective:.6f}", f"{sol.iterations} iterations", f"{sol.solve_time_s * 1e3:.1f} ms")
forces = {n: limb.force.round(1).tolist() for n, limb in sol.limbs.items() if limb.mode == "contact"}
print("contact forces [N]:", forces)
print("right knee angle [rad]:", round(sol.limbs["rleg"].joint_angles["middle"], 3))
sol.to_json("out/standing.json")
plot_posture(sol, "out/standing.png")
