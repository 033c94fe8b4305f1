"""A hand-coded reference policy: what the learned modules should converge to.

This is the oracle of LEARNING-NOTES.md ("Safety ensurance with the policies the
modules should converge to"): every primitive steers by ``y = sign(expected - phi)``
towards its expected steering angle, and the mixers choose as eqs. (17) and (20) ask.
It is used to show that each built-in scenario is solvable by a reactive controller
with the paper's structure, and as a yardstick for the learned closed loop. It is not
the paper's Table I (which is lost); the expected angles below are this module's own
choice, documented in ``docs/world.md``.

Expected steering angles (degrees, > 0 = right):

* goal seeking: ``-alpha`` clipped to +-40 (the wheel points at the goal, theta = 0).
* vacancy pursuing: towards the longest of A..E: A -40, B -20, C 0, D +20, E +40;
  "no obstacle in front" (C > 300, B and D > 250 cm, the robot's values) gives 0.
* obstacle avoiding: away from the shortest of A..E: A +20, B +40, D -40, E -20;
  C -> -40 if LeftVacancy > RightVacancy else +40, with
  LeftVacancy = B + 0.7 A + 0.5 H, RightVacancy = D + 0.7 E + 0.5 F.
* cruise: obstacle avoiding when SD < rho1 (100 cm), else vacancy pursuing
  (SD, LD = shortest, longest of A..E).
* safety ensurance: cruise when SD < rho2 (150 cm) and GD > rho2, else goal seeking.
"""

from __future__ import annotations

from .errors import WorldError

__all__ = ["ReferencePolicy", "TABLE_VP", "TABLE_OA", "run_reference"]

#: Steering towards each front URF A..E (vacancy pursuing), degrees.
TABLE_VP = (-40.0, -20.0, 0.0, 20.0, 40.0)
#: Steering away from each front URF A..E (obstacle avoiding; C is decided by the
#: vacancy test), degrees.
TABLE_OA = (20.0, 40.0, None, -40.0, -20.0)


def _sign(v):
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


class ReferencePolicy:
    """Reactive oracle for one task.

    Parameters
    ----------
    task : {"goal_seeking", "cruise", "safety_ensurance"}
    rho1 : float
        Cruise's dangerous distance (cm), eq. (17).
    rho2 : float
        Safety ensurance's dangerous distance (cm), eq. (20).
    clear_c, clear_bd : float
        "No obstacle in front": C above ``clear_c`` and B, D above ``clear_bd`` (cm).
    a, b : float
        Weights of the vacancy test (NOTES.md section 5).

    Examples
    --------
    >>> from sim.world import World, ReferencePolicy
    >>> world = World.from_scenario("two_rooms", seed=0)
    >>> policy = ReferencePolicy(world.scenario.task)
    >>> info = world.reset()
    >>> while not info.done:
    ...     info = world.step(policy(info))
    """

    def __init__(self, task="safety_ensurance", rho1=100.0, rho2=150.0, clear_c=300.0,
                 clear_bd=250.0, a=0.7, b=0.5):
        if task not in ("goal_seeking", "cruise", "safety_ensurance"):
            raise WorldError(f"task '{task}' is not allowed; allowed: goal_seeking, cruise, "
                           "safety_ensurance")
        self.task = task
        self.rho1 = rho1
        self.rho2 = rho2
        self.clear_c = clear_c
        self.clear_bd = clear_bd
        self.a = a
        self.b = b
        #: Which primitive drove the last decision: "gs", "oa" or "vp".
        self.last_choice = None

    # expected steering angles, degrees
    def goal_seeking(self, info):
        """Expected steering of goal seeking: the wheel at the goal."""
        return max(-40.0, min(40.0, -info.alpha))

    def vacancy_pursuing(self, info):
        """Expected steering of vacancy pursuing: towards the longest of A..E."""
        r = info.readings
        if r[2] > self.clear_c and r[1] > self.clear_bd and r[3] > self.clear_bd:
            return 0.0
        front = r[:5].tolist()
        return TABLE_VP[front.index(max(front))]

    def obstacle_avoiding(self, info):
        """Expected steering of obstacle avoiding: away from the shortest of A..E."""
        r = info.readings
        front = r[:5].tolist()
        k = front.index(min(front))
        if k == 2:
            left = r[1] + self.a * r[0] + self.b * r[7]
            right = r[3] + self.a * r[4] + self.b * r[5]
            return -40.0 if left > right else 40.0
        return TABLE_OA[k]

    def cruise(self, info):
        """Expected steering of cruise (eq. 17's choice)."""
        sd = float(info.readings[:5].min())
        if sd < self.rho1:
            self.last_choice = "oa"
            return self.obstacle_avoiding(info)
        self.last_choice = "vp"
        return self.vacancy_pursuing(info)

    def safety_ensurance(self, info):
        """Expected steering of safety ensurance (eq. 20's choice)."""
        sd = float(info.readings[:5].min())
        if sd < self.rho2 and info.goal_distance > self.rho2:
            return self.cruise(info)
        self.last_choice = "gs"
        return self.goal_seeking(info)

    def expected(self, info):
        """Expected steering angle for the task (degrees, > 0 = right)."""
        if self.task == "goal_seeking":
            self.last_choice = "gs"
            return self.goal_seeking(info)
        if self.task == "cruise":
            return self.cruise(info)
        return self.safety_ensurance(info)

    def __call__(self, info):
        """Steering command ``y = sign(expected - phi)`` in {-1, 0, 1}."""
        return _sign(self.expected(info) - info.phi)


def run_reference(scenario, seed=0, bump_mode=None, noise_sigma=3.0, start_jitter=(15.0, 8.0),
                  **world_kwargs):
    """Drive a scenario with the reference policy to the end of the run.

    Parameters
    ----------
    scenario : Scenario, str or os.PathLike
    seed : int
        World seed (start jitter and sensor noise).
    bump_mode : str, optional
        Default: the scenario's.
    noise_sigma : float
        Range-finder noise (cm).
    start_jitter : (float, float)
        Start perturbation (cm, degrees), see :class:`sim.world.world.World`.
    **world_kwargs
        Passed to :class:`sim.world.world.World`.

    Returns
    -------
    World
        The world at the end of the run (``world.metrics()``, ``world.trajectory``).
    """
    from .sensors import SensorParams
    from .world import World

    world = World(scenario, seed=seed, bump_mode=bump_mode, start_jitter=start_jitter,
                  sensors=SensorParams(noise_sigma=noise_sigma), **world_kwargs)
    policy = ReferencePolicy(world.scenario.task)
    info = world.observe()
    while not info.done:
        info = world.step(policy(info))
    return world
