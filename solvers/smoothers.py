"""Motion smoothers: they turn a problem's motion into a sampled trajectory.

``none`` leaves the answer unsmoothed (no trajectory; the problem scores the waypoints).
``ruckig`` (community package) computes jerk-limited state-to-state motions: time-optimal
rest to rest for a ``point-to-point`` motion; for a ``path`` one segment per waypoint,
each ending at the waypoint with the path's velocity there (a central difference under
the time law, clipped to the velocity limit) and zero acceleration, so the chained
segments stay jerk-limited, and lasting at least the time law's interval (Ruckig's
minimum duration): the motion keeps to the time law wherever the limits allow and falls
behind where they do not. Ruckig's intermediate-waypoint feature calls a cloud service
and is never used. ``toppra`` retimes the geometric path (a cubic spline through the
waypoints, parametrised by chord length s in [0, 1]) time-optimally under the velocity
and acceleration limits on a grid of five points per waypoint; the path itself is kept,
only its timing changes. TOPP-RA enforces the limits at its gridpoints only, so when the
sampled trajectory exceeds a limit the limits are tightened by the excess and the
retiming is repeated (at most four passes). Both sample at the motion's ``sample_rate_hz``.
"""

from __future__ import annotations


import numpy as np

from ocsuite.backend import Smoother
from ocsuite.formulation import PathMotion, PointToPoint, SampledTrajectory


class NoSmoother(Smoother):
    name = "none"
    kinds = ("point-to-point", "path", "none")

    def smooth(self, motion) -> None:
        return None


def _ruckig_segment(state, target, target_velocity, motion, minimum_duration=None):
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    dofs = len(target)
    inp = InputParameter(dofs)
    inp.current_position, inp.current_velocity, inp.current_acceleration = (list(v) for v in state)
    inp.target_position = list(target)
    inp.target_velocity = list(target_velocity)
    inp.max_velocity = list(motion.max_velocity)
    inp.max_acceleration = list(motion.max_acceleration)
    inp.max_jerk = list(motion.max_jerk)
    if minimum_duration is not None:
        inp.minimum_duration = float(minimum_duration)
    trajectory = Trajectory(dofs)
    result = Ruckig(dofs).calculate(inp, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise RuntimeError(f"ruckig: calculation failed ({result})")
    return trajectory


def _sample_chain(segments, rate_hz: float) -> SampledTrajectory:
    """Sample chained segments on one uniform clock, plus the final instant."""
    period = 1.0 / rate_hz
    t_out, samples = [], []
    start, n = 0.0, 0
    for segment in segments:
        end = start + segment.duration
        while n * period < end - 1e-12:
            t_out.append(n * period)
            samples.append(segment.at_time(n * period - start))
            n += 1
        start = end
    last = segments[-1]
    t_out.append(start)
    samples.append(last.at_time(last.duration))
    return SampledTrajectory(
        t=np.asarray(t_out),
        position=np.array([s[0] for s in samples]),
        velocity=np.array([s[1] for s in samples]),
        acceleration=np.array([s[2] for s in samples]),
    )


class RuckigSmoother(Smoother):
    name = "ruckig"
    kinds = ("point-to-point", "path")
    packages = ("ruckig",)

    def smooth(self, motion) -> SampledTrajectory:
        rest = np.zeros(len(motion.max_velocity))
        if isinstance(motion, PointToPoint):
            segment = _ruckig_segment((motion.start, rest, rest), motion.goal, rest, motion)
            return _sample_chain([segment], motion.sample_rate_hz)
        waypoints, times = motion.waypoints, motion.times
        velocity = np.zeros_like(waypoints)
        velocity[1:-1] = (waypoints[2:] - waypoints[:-2]) / (times[2:] - times[:-2])[:, None]
        velocity = np.clip(velocity, -motion.max_velocity, motion.max_velocity)
        state = (waypoints[0], rest, rest)
        segments = []
        for target, target_velocity, interval in zip(waypoints[1:], velocity[1:], np.diff(times)):
            segment = _ruckig_segment(state, target, target_velocity, motion, minimum_duration=interval)
            segments.append(segment)
            state = (target, target_velocity, rest)
        return _sample_chain(segments, motion.sample_rate_hz)


class ToppraSmoother(Smoother):
    name = "toppra"
    kinds = ("path",)
    packages = ("toppra",)
    passes = 4

    def smooth(self, motion: PathMotion) -> SampledTrajectory:
        import toppra
        import toppra.algorithm as algorithm
        import toppra.constraint as constraint

        toppra.setup_logging("WARNING")
        waypoints = motion.waypoints
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
        s = chord / chord[-1] if chord[-1] > 0 else np.linspace(0.0, 1.0, len(waypoints))
        s, keep = np.unique(s, return_index=True)  # repeated waypoints add nothing to the path
        path = toppra.SplineInterpolator(s, waypoints[keep])
        gridpoints = np.linspace(0.0, 1.0, 5 * len(s))
        scale_v = scale_a = 1.0
        for _ in range(self.passes):
            limits = [
                constraint.JointVelocityConstraint(np.column_stack([-motion.max_velocity, motion.max_velocity]) * scale_v),
                constraint.JointAccelerationConstraint(np.column_stack([-motion.max_acceleration, motion.max_acceleration]) * scale_a),
            ]
            trajectory = algorithm.TOPPRA(limits, path, gridpoints=gridpoints,
                                          parametrizer="ParametrizeConstAccel").compute_trajectory(0.0, 0.0)
            if trajectory is None:
                raise RuntimeError("toppra: no feasible parametrisation")
            duration = float(trajectory.duration)
            t = np.unique(np.append(np.arange(0.0, duration, 1.0 / motion.sample_rate_hz), duration))
            sampled = SampledTrajectory(t=t, position=trajectory(t), velocity=trajectory(t, 1),
                                        acceleration=trajectory(t, 2))
            # TOPP-RA holds the limits at its gridpoints; between them the spline's
            # curvature can exceed them, so the limits are tightened until the samples comply
            ratio_v = float(np.max(np.abs(sampled.velocity) / motion.max_velocity))
            ratio_a = float(np.max(np.abs(sampled.acceleration) / motion.max_acceleration))
            if ratio_v <= 1.0 + 1e-3 and ratio_a <= 1.0 + 1e-3:
                break
            scale_v /= max(ratio_v, 1.0) * 1.002
            scale_a /= max(ratio_a, 1.0) * 1.002
        return sampled


SMOOTHERS = [NoSmoother(), RuckigSmoother(), ToppraSmoother()]
