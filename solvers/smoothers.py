"""Motion smoothers: they turn a problem's motion into a sampled trajectory.

``none`` leaves the answer unsmoothed (no trajectory, no motion metrics).
``ruckig`` computes a time-optimal jerk-limited state-to-state motion (rest to rest)
with the community Ruckig package and samples it at the motion's sample rate; the
cloud-backed intermediate-waypoint feature is never used.
"""

from __future__ import annotations

import importlib.util

import numpy as np

from problems.formulation import PointToPoint, SampledTrajectory


class Smoother:
    name: str = ""
    kinds: tuple[str, ...] = ()
    packages: tuple[str, ...] = ()

    def available(self) -> bool:
        return all(importlib.util.find_spec(p) is not None for p in self.packages)

    def smooth(self, motion) -> SampledTrajectory | None:  # pragma: no cover
        raise NotImplementedError


class NoSmoother(Smoother):
    name = "none"
    kinds = ("point-to-point",)

    def smooth(self, motion) -> None:
        return None


class RuckigSmoother(Smoother):
    name = "ruckig"
    kinds = ("point-to-point",)
    packages = ("ruckig",)

    def smooth(self, motion: PointToPoint) -> SampledTrajectory:
        from ruckig import InputParameter, Result, Ruckig, Trajectory

        dofs = len(motion.start)
        inp = InputParameter(dofs)
        inp.current_position = list(motion.start)
        inp.target_position = list(motion.goal)
        inp.max_velocity = list(motion.max_velocity)
        inp.max_acceleration = list(motion.max_acceleration)
        inp.max_jerk = list(motion.max_jerk)
        trajectory = Trajectory(dofs)
        result = Ruckig(dofs).calculate(inp, trajectory)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"ruckig: calculation failed ({result})")
        duration = trajectory.duration
        count = max(2, int(np.ceil(duration * motion.sample_rate_hz)) + 1)
        t = np.linspace(0.0, duration, count)
        samples = [trajectory.at_time(ti) for ti in t]
        return SampledTrajectory(
            t=t,
            position=np.array([s[0] for s in samples]),
            velocity=np.array([s[1] for s in samples]),
            acceleration=np.array([s[2] for s in samples]),
        )


SMOOTHERS = [NoSmoother(), RuckigSmoother()]
