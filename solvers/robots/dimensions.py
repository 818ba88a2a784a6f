"""A robot's overall dimensions, read from its `RobotModel`: what a task placed in the robot's size needs.

    from solvers.robots.dimensions import robot_dimensions
    dims = robot_dimensions(load_robot("g1"))      # RobotDimensions(leg_length=0.664, ..., foot_half_width=0.035)
    ratios = dims.ratios(robot_dimensions(coman()))  # each length over coman()'s: 1.0 exactly for coman() itself

Every field is a length [m] computed from the model alone (any robot: `coman()`, a URDF robot, a JSON robot),
averaged over the two sides where a robot has two:

| field | what it is |
|---|---|
| leg_length | thigh + shank: hip root point to sole point, leg straight |
| arm_length | upper arm + forearm: shoulder root point to hand point, arm straight |
| hip_width | distance between the two hip root points (across the torso, e2) |
| shoulder_width | distance between the two shoulder root points (across the torso, e2) |
| torso_height | height of the shoulder root points above the hip root points (along e3) |
| foot_half_width | half-width of the sole's square in the CoP constraint (`Limb.patch_half_width`) |

Nothing here is a guess: the same model gives the same numbers, and two models compare field by field.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from solvers.robots.model import RobotModel


@dataclass(frozen=True)
class RobotDimensions:
    """Overall dimensions of a robot [m] (see the module docstring for each field)."""

    leg_length: float
    arm_length: float
    hip_width: float
    shoulder_width: float
    torso_height: float
    foot_half_width: float

    def ratios(self, reference: RobotDimensions) -> dict[str, float]:
        """Each field over the same field of `reference` [-]; exactly 1.0 where the two are equal."""
        mine, theirs = asdict(self), asdict(reference)
        return {k: mine[k] / theirs[k] for k in mine}

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def robot_dimensions(robot: RobotModel) -> RobotDimensions:
    """The dimensions of `robot` (see the module docstring)."""
    legs = [robot.limbs["rleg"], robot.limbs["lleg"]]
    arms = [robot.limbs["rarm"], robot.limbs["larm"]]
    hips_z = 0.5 * (legs[0].root_offset[2] + legs[1].root_offset[2])
    shoulders_z = 0.5 * (arms[0].root_offset[2] + arms[1].root_offset[2])
    return RobotDimensions(
        leg_length=0.5 * (legs[0].reach + legs[1].reach),
        arm_length=0.5 * (arms[0].reach + arms[1].reach),
        hip_width=abs(legs[1].root_offset[1] - legs[0].root_offset[1]),
        shoulder_width=abs(arms[1].root_offset[1] - arms[0].root_offset[1]),
        torso_height=shoulders_z - hips_z,
        foot_half_width=0.5 * (legs[0].patch_half_width + legs[1].patch_half_width),
    )
