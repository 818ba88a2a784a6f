"""Tasks: what each limb must do (contact or reach) and where, the paper's six canonical tasks, and samplers.

* `solvers.tasks.task`: `Task`, `LimbTask`, `contact`, `reach`, `validate_task` (JSON in and out);
* `solvers.tasks.canonical`: the six canonical tasks of the paper (Fig. 5), by name;
* `solvers.tasks.sampling`: seeded task families around them (`TaskSampler`), with range settings.
"""

from solvers.tasks.canonical import canonical_task, canonical_task_names
from solvers.tasks.task import LimbTask, Task, contact, reach, validate_task

__all__ = ["LimbTask", "Task", "canonical_task", "canonical_task_names", "contact", "reach", "validate_task"]
