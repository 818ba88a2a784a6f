"""The objective weights of the posture NLP (paper eq. 8, and eq. 9 for the joint-space model) and its
variants, shared by every formulation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Variant = Literal["I", "II", "III"]  # paper Sec. III-A.4: I with joint limits, II without, III = II then I


@dataclass(frozen=True)
class ObjectiveWeights:
    """Paper eq. 8: Q_tau Σ|t|² + Q_F Σ|F|² + Q_lin (-αᵀb + β Σ σ (x1 - x2)ᵀ Nx), all normalised.

    The β sum runs over contact limbs (Nx is the contact surface's sagittal axis; free and reach limbs have
    none). σ = +1 for limbs whose middle joint points backward (elbows), -1 for forward (knees): the paper's
    formula with each leg's Nx flipped, so that a task's Nx can always be the natural "toe" direction.

    Free limbs have no β term and zero joint torque in every vertical arrangement (hanging, pointing up, or
    folded), so eq. 8 ties several postures of a free limb (see README, "Findings").
    """

    torque: float = 1.0
    force: float = 0.0
    linear: float = 1.0
    beta: float = 0.01
    alpha: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def to_dict(self) -> dict[str, object]:
        return {
            "torque": self.torque,
            "force": self.force,
            "linear": self.linear,
            "beta": self.beta,
            "alpha": list(self.alpha),
        }
