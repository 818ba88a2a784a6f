"""Build once, solve many: slide the quadruped's hands forward, warm-starting each solve from the last.

Each solution carries IPOPT's multipliers, so every re-solve takes the warm path (`sol.start == "warm"`): a few
iterations instead of about 25 from a random start.
"""

import numpy as np

from solvers import PostureProblem, Task, canonical_task, coman, contact

robot = coman()
base = canonical_task("quadruped_sym")
problem = PostureProblem(robot, base, variant="II")
sol = problem.solve(seed=0)
for dx in np.linspace(0.0, 0.15, 6):
    limbs = dict(base.limbs)
    for hand in ("rarm", "larm"):
        lt = base.limbs[hand]
        moved = lt.point + np.array([dx, 0.0, 0.0])
        limbs[hand] = contact(moved, lt.frame[2], lt.frame[0], lt.friction, lt.contact_type)
    sol = problem.solve(task=Task(f"hands +{dx:.2f} m", limbs), init=sol)
    print(
        f"hands +{dx:.2f} m: {sol.status}, {sol.start} start, {sol.iterations:3d} it, "
        f"{sol.solve_time_s * 1e3:5.1f} ms, base height {sol.base[2]:.3f} m"
    )
print("problem builds:", problem.n_builds)
