"""The paper's studies: convergence from random starts (Fig. 5), problem sizes (Table I).

`mol-env study convergence` and `mol-env study sizes` front them; the logic lives here.
"""
