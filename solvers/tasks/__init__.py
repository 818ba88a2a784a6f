"""Tasks: what each limb must do (contact or reach) and where, the paper's six canonical tasks, and samplers.

* `solvers.tasks.task`: `Task`, `LimbTask`, `contact`, `reach`, `validate_task` (JSON in and out);
* `solvers.tasks.canonical`: the six canonical tasks of the paper (Fig. 5), by name;
* `solvers.tasks.sampling`: seeded task families around them (`TaskSampler`), with range settings;
* `solvers.tasks.general`: the general generator of every contact structure on varied terrain, for any robot
  (`GeneralTaskSampler`, `sample_general_task`; train and held-out splits);
* `solvers.tasks.feasibility`: the structure key of a task, the reach screen and the proof by a solve.
"""

from solvers.tasks.canonical import canonical_task, canonical_task_names
from solvers.tasks.feasibility import prove_feasible, reach_screen, structure_key
from solvers.tasks.general import GeneralTaskSampler, sample_general_task, task_split
from solvers.tasks.task import LimbTask, Task, contact, reach, validate_task

__all__ = [
    "GeneralTaskSampler",
    "LimbTask",
    "Task",
    "canonical_task",
    "canonical_task_names",
    "contact",
    "prove_feasible",
    "reach",
    "reach_screen",
    "sample_general_task",
    "structure_key",
    "task_split",
    "validate_task",
]
