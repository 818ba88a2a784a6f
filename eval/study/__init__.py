"""The paper's studies: convergence from random starts (Fig. 5, `convergence`), perturbations of one nominal start
(Fig. 6, `perturbation`), objective configurations A–F (Fig. 7, `objective`), problem sizes (Table I, `sizes`),
the PyBullet hold test of the reported optima (`hold`), their figures (`figures`) and the Markdown report
(`report`, with its sections in `report_md`).

`mol-env study convergence|perturbation|objective|sizes|hold|report` front them; the logic lives here.
"""
