"""The car: dimensions, steering (eq. 14) and bicycle kinematics.

The paper's robot (Sec. VI) is a modified elderly-assistance vehicle, 120 cm long and
45 cm wide, rear-wheel drive with an encoder on the rear axle, front-wheel steering
limited to +-40 degrees. Its pose is that of the **midpoint of the rear axle** (the
point the encoder's odometry tracks and the point a bicycle model moves without side
slip): ``(x, y)`` in cm and heading ``psi``, 0 along +x, counter-clockwise.

Steering follows eq. (14): ``phi_{t+1} = clip(phi_t + 5 y_t, -40, 40)`` degrees with
``y_t in [-1, 1]``; ``phi > 0`` steers to the **right**, so the yaw rate of the
bicycle model is ``dpsi/dt = -v tan(phi) / L``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RobotParams", "steer", "footprint_local", "footprint_world"]


@dataclass(frozen=True)
class RobotParams:
    """Vehicle and control-loop constants.

    Attributes
    ----------
    length, width : float
        Body size (cm): 120 x 45 as in the paper.
    wheelbase : float
        Rear axle to front axle (cm).
    rear_overhang : float
        Rear bumper to rear axle (cm); the front overhang is
        ``length - wheelbase - rear_overhang``.
    speed : float
        Forward speed (cm/s), constant (the paper's actions steer only).
    reverse_speed : float
        Speed of the backward model's straight reverse (cm/s).
    period : float
        Control period (s): one ``World.step`` = one decision of the agent.
    phi_max : float
        Steering limit (degrees).
    steer_step : float
        Steering change for ``y = +-1`` (degrees per control period), eq. (14).
    substeps : int
        Physics steps of pymunk per control period.
    """

    length: float = 120.0
    width: float = 45.0
    wheelbase: float = 100.0
    rear_overhang: float = 10.0
    speed: float = 40.0
    reverse_speed: float = 40.0
    period: float = 0.15
    phi_max: float = 40.0
    steer_step: float = 5.0
    substeps: int = 3

    @property
    def step_length(self):
        """Distance driven per control period (cm)."""
        return self.speed * self.period

    @property
    def min_turn_radius(self):
        """Turning radius of the rear-axle midpoint at full lock (cm)."""
        return self.wheelbase / math.tan(math.radians(self.phi_max))


def steer(phi, y, params: RobotParams):
    """Eq. (14): the next front-wheel angle.

    Parameters
    ----------
    phi : float
        Current wheel angle (degrees, > 0 = right).
    y : float
        Steering command in [-1, 1] (clipped).
    params : RobotParams

    Returns
    -------
    float
        ``clip(phi + steer_step * clip(y, -1, 1), -phi_max, phi_max)`` degrees.
    """
    y = -1.0 if y < -1.0 else (1.0 if y > 1.0 else y)
    phi = phi + params.steer_step * y
    lim = params.phi_max
    return -lim if phi < -lim else (lim if phi > lim else phi)


def footprint_local(params: RobotParams):
    """Body outline in the vehicle frame (origin rear-axle midpoint, x forward), (4, 2) cm."""
    x0 = -params.rear_overhang
    x1 = params.length - params.rear_overhang
    hw = params.width / 2.0
    return np.array([(x0, -hw), (x1, -hw), (x1, hw), (x0, hw)])


def footprint_world(x, y, psi, params: RobotParams):
    """Body outline in the world for pose ``(x, y, psi)`` (cm, cm, rad), (4, 2) cm."""
    c, s = math.cos(psi), math.sin(psi)
    local = footprint_local(params)
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])
