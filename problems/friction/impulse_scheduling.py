"""Impulse-width scheduling for a PID + impulse controller under LuGre friction (van Duin et al.).

A unit mass with LuGre friction (eqs. 1-4, :mod:`problems.friction`) must reach a
position step. The hybrid controller of Fig. 3 runs a PID at the control rate (4 kHz in
the bundled file) and, every impulse period tau_s = 10 ms, adds a rectangular pulse of
fixed height |f_p| > F_s and a width on a grid of increments (a multiple of the control
sample, 0.25 ms in the bundled file). What a controller
backend decides, once per impulse period, is the pulse: its width, its sign and whether
the controller is enabled at all (kind ``control``).

From the displacement table (Fig. 6: the net displacement of one pulse from rest, per
width, see :func:`design`) the task derives d1 (the smallest width whose movement is
non-elastic: it keeps more than half of its largest displacement at rest), d2 (the
next), the switching bound 0.95 d1 / 2 (< d1 / 2, eq. 10) and the dead zone
(d2 - d1) / 2 (eq. 11). Controllers see only the nominal plant (the Fig. 7 table); a
Monte-Carlo instance perturbs the plant they act on.

Verification re-simulates the returned decisions from rest with the model and scores the
trace: final |error|, the limit cycle's mean peak to peak as Fig. 7 measures it
(:func:`mean_peak_to_peak`) and its range over the last third of the horizon, time to
settle in the dead zone, pulses used (and how many of them eq. 9 widened), dead-zone
entries, re-activations, control effort;
with a smoothed reference (``ruckig``: a jerk-limited reference for a larger move,
against a plain step) also overshoot and settling time.
"""

from __future__ import annotations


import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ocsuite.problems.friction import lugre as friction
from ocsuite.cache import cached
from ocsuite.errors import InputError
from ocsuite.formulation import PointToPoint, SampledTrajectory, Verification
from ocsuite.problems.instances import Instance, check_count, file_schema, key_path, merged_instances

INSTANCE_FILE = "impulse_scheduling.toml"  # the bundled instance file
NAME = "impulse_scheduling"
# bump when the model, a formulation or the verification changes: rows carry it in formulation_version
FORMULATION_VERSION = 4
MOTION_KIND = "point-to-point"
DRAW = "/draw="  # a Monte-Carlo draw's instance name: <family>/draw=<k>


def is_draw(name: str) -> bool:
    """Whether an instance is a draw of a Monte-Carlo family."""
    return DRAW in name



_positive = {"type": "number", "exclusiveMinimum": 0}
_number = {"type": "number"}
PLANT_SCHEMA = {"type": "object", "additionalProperties": False,
                "properties": {k: _number for k in ("F_s", "F_C", "sigma_0", "sigma_1", "F_v", "v_s", "v_d", "mass")}}
CONTROLLER_REQUIRED = ("sample_rate_hz", "impulse_period_s", "width_increment_s", "pulse_height", "k_pwm", "kp", "ki", "kd")
# an instance's controller (and plant) table is merged key by key over [defaults]' (see expand)
CONTROLLER_SCHEMA = {
    "type": "object", "additionalProperties": False,
    "properties": {"sample_rate_hz": _positive, "impulse_period_s": _positive, "width_increment_s": _number,
                   "pulse_height": _number,
                   "k_pwm": {"anyOf": [_positive, {"const": "eq8"}]},
                   "kp": _number, "ki": _number, "kd": _number,
                   "planning_periods": {"type": "integer", "minimum": 1, "maximum": 8},
                   "displacement_read": {"enum": ["rest", "period", "peak"]},
                   "plastic_fraction": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 1},
                   "switching_bound_fraction": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 1},
                   "dead_zone_reading": {"enum": ["band", "full-width"]}},
}
# the choices the paper leaves open, where an instance file does not set them (see configuration.toml)
CHOICES = {"displacement_read": "rest", "plastic_fraction": 0.5, "switching_bound_fraction": 0.95,
           "dead_zone_reading": "band", "planning_periods": 2}
INSTANCE_PROPERTIES = {
    "name": {"type": "string", "minLength": 1},
    "description": {"type": "string"},
    "plant": PLANT_SCHEMA,
    "controller": CONTROLLER_SCHEMA,
    "step": _number,
    "horizon_s": _positive,
    "reference_limits": {"type": "object", "additionalProperties": False,
                         "required": ["max_velocity", "max_acceleration", "max_jerk"],
                         "properties": {"max_velocity": _positive, "max_acceleration": _positive, "max_jerk": _positive}},
    "monte_carlo": {"type": "object", "additionalProperties": False, "required": ["draws", "seed", "friction_spread", "step_range"],
                    "properties": {"draws": {"type": "integer", "minimum": 1}, "seed": {"type": "integer", "minimum": 0},
                                   "friction_spread": {"type": "number", "minimum": 0, "exclusiveMaximum": 1},
                                   "step_range": {"type": "array", "items": _number, "minItems": 2, "maxItems": 2}}},
}
SCHEMA = file_schema(NAME, INSTANCE_PROPERTIES)
PLANT_KEYS = ("F_s", "F_C", "sigma_0", "sigma_1", "F_v", "v_s", "v_d")


# -- instances ---------------------------------------------------------------------------------
def _fail(source, where, expected) -> InputError:
    return InputError(f"{source}: {key_path(where)}: {expected}")


def _whole_multiple(value: float, unit: float) -> bool:
    ratio = value / unit
    return math.isfinite(ratio) and ratio >= 1 - 1e-9 and abs(ratio - round(ratio)) < 1e-6


def expand(doc: dict, source: str) -> list[Instance]:
    out: list[Instance] = []
    defaults = doc.get("defaults", {})
    for where, raw, inst in merged_instances(doc, source, ("plant", "controller", "horizon_s")):
        merged_plant = {**defaults.get("plant", {}), **raw.get("plant", {})}
        try:
            plant = friction.LuGreParams(**{k: float(v) for k, v in merged_plant.items()})
        except ValueError as err:
            name, message = str(err).split(": ", 1)
            raise _fail(source, where + ["plant", name], message) from None
        c = {**CHOICES, **defaults.get("controller", {}), **raw.get("controller", {})}
        for key in CONTROLLER_REQUIRED:
            if key not in c:
                raise _fail(source, where + ["controller", key], "required key is missing (not in the instance nor in [defaults])")
        sample = 1.0 / c["sample_rate_hz"]
        if not c["width_increment_s"] > 0:
            raise _fail(source, where + ["controller", "width_increment_s"], f"expected a positive width increment, got {c['width_increment_s']}")
        if not _whole_multiple(c["width_increment_s"], sample):
            raise _fail(source, where + ["controller", "width_increment_s"],
                        f"expected a whole multiple of the {sample:g} s control sample (a finer width grid than the sampling allows), got {c['width_increment_s']}")
        if not _whole_multiple(c["impulse_period_s"], c["width_increment_s"]):
            raise _fail(source, where + ["controller", "impulse_period_s"], "expected a whole multiple of width_increment_s")
        if not c["pulse_height"] > plant.F_s:
            raise _fail(source, where + ["controller", "pulse_height"], f"expected a pulse height above the static friction F_s = {plant.F_s}, got {c['pulse_height']}")
        if not _whole_multiple(inst["horizon_s"], c["impulse_period_s"]):
            raise _fail(source, where + ["horizon_s"], "expected a whole number of impulse periods")
        nominal = {k: getattr(plant, k) for k in PLANT_KEYS + ("mass",)}
        base = {"plant": nominal, "nominal_plant": nominal, "controller": dict(c),
                "horizon_s": float(inst["horizon_s"]), "reference_limits": inst.get("reference_limits"),
                "description": inst.get("description", "")}
        if "monte_carlo" in inst:
            mc = inst["monte_carlo"]
            low, high = mc["step_range"]
            if not 0 < low <= high:
                raise _fail(source, where + ["monte_carlo", "step_range"], f"expected 0 < low <= high, got [{low}, {high}]")
            rng = np.random.default_rng(mc["seed"])
            for k in range(check_count(source, where + ["monte_carlo", "draws"], mc["draws"], "instances")):
                scale = 1.0 + rng.uniform(-mc["friction_spread"], mc["friction_spread"], len(PLANT_KEYS))
                drawn = {key: getattr(plant, key) * s for key, s in zip(PLANT_KEYS, scale)}
                if drawn["F_C"] > drawn["F_s"]:
                    drawn["F_C"] = drawn["F_s"]
                step = float(rng.uniform(low, high)) * (1 if rng.random() < 0.5 else -1)
                out.append(Instance(NAME, f"{raw['name']}{DRAW}{k:04d}",
                                    {**base, "plant": {**base["plant"], **drawn}, "step": step}, source))
        else:
            if "step" not in inst or inst["step"] == 0:
                raise _fail(source, where + ["step"], "expected a non-zero position step")
            out.append(Instance(NAME, raw["name"], {**base, "step": float(inst["step"])}, source))
    return out


# -- the control task -----------------------------------------------------------------------------
def eq6_width(error: float, k_pwm: float, pulse_height: float, period: int, increment: int, min_width: int) -> int:
    """Eqs. 6-7: Delta = k_pwm |e| tau_s / |f_p| (tau_s when k_pwm |e| > |f_p|), in samples,
    rounded to the width grid (``increment`` samples), clipped to [``min_width``, tau_s]."""
    if k_pwm * abs(error) > pulse_height:
        return period
    width = int(round(k_pwm * abs(error) * period / pulse_height / increment)) * increment
    return int(min(max(width, min_width), period))


def matched_k_pwm(widths: np.ndarray, table: np.ndarray, usable: np.ndarray, controller: dict,
                  params: friction.LuGreParams) -> float:
    """Sec. 2.3's procedure for the pulse width gain: "experimentally determined by matching
    the mechanism's observed displacement d to the calculated pulse width t_p using the
    equation of motion (eq. 8) ... iteratively adjusted until the net displacement for each
    incremental pulse width is as small as practical".

    The observed displacements are the displacement table (the model stands in for the
    mechanism). Eq. 8, d = f_p (f_p - f_C) t_p^2 / (2 m f_C), gives the width t_p that should
    move the mass by d1; eq. 6 with Delta = t_p at e = d1 gives the starting gain. The gain is
    then adjusted over quarter-octave steps (1/16 to 16 times the start) to make the
    worst relative error left by one pulse, over errors equal to each plastic width's
    observed displacement, as small as possible; of equal gains the one nearest the
    eq. 8 start is kept. ``widths`` in samples, ``table`` the observed displacements."""
    c = controller
    height, period_s = c["pulse_height"], c["impulse_period_s"]
    sample = 1.0 / c["sample_rate_hz"]
    increment = int(round(c["width_increment_s"] / sample))
    period = int(round(period_s / sample))
    d1 = float(table[usable[0]])
    t_eq8 = math.sqrt(2.0 * params.mass * params.F_C * d1 / (height * (height - params.F_C)))
    start = t_eq8 * height / (d1 * period_s)
    index = {int(w): k for k, w in enumerate(widths)}

    def left(gain: float) -> float:
        worst = 0.0
        for i in usable:
            e = float(table[i])
            w = eq6_width(e, gain, height, period, increment, int(widths[usable[0]]))
            worst = max(worst, abs(e - float(table[index[w]])) / e)
        return worst

    candidates = start * 2.0 ** (np.arange(-16, 17) / 4.0)
    return float(min(candidates, key=lambda g: (round(left(g), 9), abs(math.log(g / start)))))


@functools.lru_cache(maxsize=64)
@cached  # the pulse simulations of one table, the same for every report of the bundled controller
def design(controller_items: tuple, nominal: tuple = ()) -> dict:
    """The displacement table (Fig. 6) and the derived d1, d2, switching bound and dead zone
    for the nominal plant (what the controllers know), and the pulse width gain.

    Each width's pulse is measured from rest (:func:`problems.friction.lugre.pulse_response`):
    its peak, one impulse period after it started (where the closed loop decides the next
    pulse) and at rest. Which of the three the table holds is ``displacement_read``: the
    paper does not say when Fig. 6's displacements are read; the bundled choice is at rest
    (Fig. 6 plots "displacements as a function of pulse width", a pulse's net movement).
    d1 is the smallest width whose movement is non-elastic (Sec. 3.1): it keeps more than
    ``plastic_fraction`` of its peak at rest (:attr:`PulseResponse.plastic` at 0.5); d2 the
    next. The switching bound is ``switching_bound_fraction`` d1 / 2 (eq. 10: below d1 / 2),
    the dead zone (d2 - d1) / 2 (eq. 11). ``k_pwm = "eq8"`` is Sec. 2.3's procedure
    (:func:`matched_k_pwm`)."""
    c = {**CHOICES, **dict(controller_items)}
    params = friction.LuGreParams(**dict(nominal)) if nominal else friction.LuGreParams.from_paper()
    sample = 1.0 / c["sample_rate_hz"]
    increment = int(round(c["width_increment_s"] / sample))
    period = int(round(c["impulse_period_s"] / sample))
    widths = np.arange(increment, period + 1, increment)  # in samples
    responses = [friction.pulse_response(w * sample, c["pulse_height"], c["impulse_period_s"], params, sample_period=sample)
                 for w in widths]
    rest = np.array([r.rest for r in responses])
    seen = np.array([r.seen for r in responses])
    peak = np.array([r.peak for r in responses])
    table = {"rest": rest, "period": seen, "peak": peak}[c["displacement_read"]]
    usable = np.flatnonzero([abs(r.rest) > c["plastic_fraction"] * abs(r.peak) for r in responses])
    if len(usable) < 2:
        raise ValueError("controller: fewer than two pulse widths give plastic motion; raise pulse_height or the impulse period")
    d1, d2 = float(table[usable[0]]), float(table[usable[1]])
    k_pwm = matched_k_pwm(widths, table, usable, c, params) if c["k_pwm"] == "eq8" else float(c["k_pwm"])
    dead_zone = (d2 - d1) / 2.0
    return {"sample": sample, "increment": increment, "period": period, "widths": widths, "table": table,
            "table_rest": rest, "table_seen": seen, "table_peak": peak, "usable": usable, "d1": d1, "d2": d2,
            "min_width": int(widths[usable[0]]), "k_pwm": k_pwm,
            "switching_bound": c["switching_bound_fraction"] * d1 / 2.0, "dead_zone": dead_zone,
            # where the controller switches off: inside the band |e| <= dead zone / 2, or below the dead zone
            "disable_bound": dead_zone / 2.0 if c["dead_zone_reading"] == "band" else dead_zone,
            "elastic_limit": params.elastic_limit}


@dataclass
class ControlTask:
    """The closed loop a ``control`` backend drives: plant, PID stage, pulse actuator.

    Backends call :meth:`reset`, then per impulse period read :meth:`error` and call
    :meth:`apply` with (width in samples, sign, enabled)."""

    key: str
    plant: np.ndarray
    controller: dict
    periods: int
    widths: np.ndarray           # candidate widths (samples), multiples of the increment
    table: np.ndarray            # displacement per width (Fig. 6), nominal plant
    usable: np.ndarray           # indices of plastic widths
    d1: float
    d2: float
    min_width: int
    switching_bound: float
    dead_zone: float
    disable_bound: float         # |e| below which the dead zone switches the controller off
    k_pwm: float                 # eq. 6's gain (Sec. 2.3's procedure where the file says "eq8")
    period_samples: int
    sample_period: float
    elastic_limit: float
    kind: str = field(default="control", init=False)

    def reset(self, reference: np.ndarray) -> None:
        self.reference = np.asarray(reference, dtype=float)
        self.state = np.zeros(3)
        self.pid = np.zeros(2)
        self.k = 0

    def error(self) -> float:
        return float(self.reference[min(self.k * self.period_samples, len(self.reference) - 1)] - self.state[0])

    def moving(self) -> bool:
        """Whether the last control sample moved the mass by more than the elastic limit."""
        return abs(self.state[0] - self.pid[1]) > self.elastic_limit

    def apply(self, width: int, sign: int, enabled: bool) -> tuple[np.ndarray, np.ndarray]:
        """Run one impulse period with this decision; its positions and inputs per sample."""
        from ocsuite.problems.friction.plant import hybrid_period  # numba, loaded where the loop first runs

        c = self.controller
        start = self.k * self.period_samples
        ref = self.reference[start:start + self.period_samples]
        out = hybrid_period(self.state, self.pid, ref, float(sign) * c["pulse_height"], int(width), bool(enabled),
                            np.array([c["kp"], c["ki"], c["kd"]]), self.period_samples, self.sample_period,
                            friction.SUBSTEPS, self.plant)
        self.k += 1
        return out


@dataclass(frozen=True)
class ControlData:
    reference: np.ndarray


def formulations(instance: Instance) -> list[str]:
    return ["closed-loop"]


def formulation_kinds(formulation: str) -> frozenset[str]:
    return frozenset({"control"})


def formulation_key(instance: Instance, formulation: str) -> str:
    return f"{NAME}:{instance.source}:{instance.name}"


def objective_sense(instance: Instance) -> str:
    return "min"


def _design(instance: Instance) -> dict:
    nominal = instance.data.get("nominal_plant")
    known = () if nominal is None or friction.LuGreParams(**nominal) == friction.LuGreParams.from_paper() \
        else tuple(sorted(nominal.items()))
    return design(tuple(sorted(instance.data["controller"].items())), known)


def _plant(instance: Instance) -> friction.LuGreParams:
    return friction.LuGreParams(**instance.data["plant"])


def build(instance: Instance, formulation: str) -> ControlTask:
    d = _design(instance)
    return ControlTask(
        key=formulation_key(instance, formulation), plant=_plant(instance).as_array(),
        controller={**CHOICES, **instance.data["controller"], "k_pwm": d["k_pwm"]},
        periods=int(round(instance.data["horizon_s"] / instance.data["controller"]["impulse_period_s"])),
        widths=d["widths"], table=d["table"], usable=d["usable"], d1=d["d1"], d2=d["d2"], min_width=d["min_width"],
        switching_bound=d["switching_bound"], dead_zone=d["dead_zone"], disable_bound=d["disable_bound"],
        k_pwm=d["k_pwm"], period_samples=d["period"],
        sample_period=d["sample"], elastic_limit=d["elastic_limit"])


def samples(instance: Instance) -> int:
    return int(round(instance.data["horizon_s"] * instance.data["controller"]["sample_rate_hz"]))


def reference_motion(instance: Instance) -> PointToPoint | None:
    lim = instance.data["reference_limits"]
    if not lim:
        return None
    return PointToPoint(start=np.zeros(1), goal=np.array([instance.data["step"]]),
                        max_velocity=np.array([lim["max_velocity"]]), max_acceleration=np.array([lim["max_acceleration"]]),
                        max_jerk=np.array([lim["max_jerk"]]), sample_rate_hz=instance.data["controller"]["sample_rate_hz"])


def data(instance: Instance, formulation: str, reference: SampledTrajectory | None = None) -> ControlData:
    n = samples(instance)
    if reference is None:
        return ControlData(np.full(n, instance.data["step"]))
    values = reference.position[:, 0]
    out = np.full(n, instance.data["step"])
    out[:min(n, len(values))] = values[:n]
    return ControlData(out)


# -- verification --------------------------------------------------------------------------------------
def mean_peak_to_peak(levels: np.ndarray, threshold: float) -> float:
    """Fig. 7's "mean peak to peak oscillation": the mean distance between successive
    turning points of ``levels`` (the positions at the end of each impulse period over the
    settled part), a reversal counting once the motion has gone back by more than
    ``threshold``; 0 when the positions do not oscillate."""
    extremes: list[float] = []
    direction, pivot = 0, 0.0  # +1 rising, -1 falling; pivot: the extreme of the current move
    low = high = float(levels[0]) if len(levels) else 0.0
    for level in map(float, levels[1:]):
        if direction == 0:  # before the first move: the start is not a turning point
            low, high = min(low, level), max(high, level)
            if level - low > threshold:
                direction, pivot = 1, level
            elif high - level > threshold:
                direction, pivot = -1, level
        elif (level - pivot) * direction >= 0:
            pivot = level
        elif (pivot - level) * direction > threshold:
            extremes.append(pivot)
            direction, pivot = -direction, level
    return float(np.mean(np.abs(np.diff(extremes)))) if len(extremes) >= 2 else 0.0


def replay(instance: Instance, decisions: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and inputs per sample, re-simulated from rest from the decisions."""
    task = build(instance, "closed-loop")
    task.reset(reference)
    periods = [task.apply(int(width), int(sign), bool(enabled)) for width, sign, enabled in decisions]
    return np.concatenate([pos for pos, _ in periods]), np.concatenate([u for _, u in periods])


def verify(instance: Instance, formulation: str, x: np.ndarray, given: ControlData | None = None) -> Verification:
    task = build(instance, formulation)
    reference = (given or data(instance, formulation)).reference
    increment = int(round(task.controller["width_increment_s"] * task.controller["sample_rate_hz"]))
    decisions = np.asarray(x, dtype=float).reshape(-1, 3)
    valid = (len(decisions) == task.periods
             and np.all(np.isin(decisions[:, 1], (-1, 0, 1))) and np.all(np.isin(decisions[:, 2], (0, 1)))
             and np.all((decisions[:, 0] >= 0) & (decisions[:, 0] <= task.period_samples))
             and np.all(decisions[:, 0] % increment == 0))
    positions, inputs = replay(instance, decisions, reference)
    t = task.sample_period * np.arange(1, len(positions) + 1)
    error = reference - positions
    final = float(abs(error[-1]))
    tail = positions[int(len(positions) * 2 / 3):]
    tail_error = float(np.max(np.abs(error[int(len(error) * 2 / 3):])))
    outside = np.flatnonzero(np.abs(error) >= task.disable_bound)
    settle = float(t[outside[-1]]) if len(outside) and outside[-1] < len(t) - 1 else (0.0 if not len(outside) else math.nan)
    enabled = decisions[:, 2] > 0
    pulses = decisions[:, 0] * (decisions[:, 1] != 0) * enabled
    step = instance.data["step"]
    # |e| as the controller saw it at each period's decision (the mass starts at rest at 0)
    starts = np.arange(len(decisions)) * task.period_samples
    seen = np.abs(reference[np.minimum(starts, len(reference) - 1)]
                  - np.concatenate([[0.0], positions[starts[1:] - 1]]))
    period_ends = positions[task.period_samples - 1::task.period_samples]
    in_band = (seen >= task.disable_bound) & (seen < task.switching_bound)  # where eq. 9 widens a pulse
    inside = seen < task.disable_bound
    shifted = (pulses > 0) & in_band
    off = np.flatnonzero(~enabled)
    first_off = int(off[0]) if len(off) else len(enabled)
    back_on = np.flatnonzero(enabled[first_off:])
    again = first_off + int(back_on[0]) if len(back_on) else len(enabled)
    on = np.flatnonzero(enabled)
    period_s = task.period_samples * task.sample_period
    metrics = {
        "final_error": final,
        "tail_error": tail_error,
        # at the end of each impulse period (where the next pulse is decided), last third
        "limit_cycle_pp": mean_peak_to_peak(period_ends[len(period_ends) * 2 // 3:], 0.05 * task.d1),
        "limit_cycle_range": float(tail.max() - tail.min()),
        "settle_time_s": settle,
        "in_dead_zone": bool(final < task.disable_bound),
        "pulses": int(np.count_nonzero(pulses)),
        # pulses decided with |e| between the dead zone and the switching bound: for
        # limit-cycle-offset exactly the pulses eq. 9 widened, for the other laws the ones it would
        "offset_pulses": int(np.count_nonzero(shifted)),
        # Fig. 9: the shifts before the controller first switches off, and after it is re-activated
        "shifts_before_disable": int(np.count_nonzero(shifted[:first_off])),
        "shifts_after_reactivation": int(np.count_nonzero(shifted[again:])),
        "first_disable_s": first_off * period_s if first_off < len(enabled) else math.nan,
        "first_reactivation_s": again * period_s if again < len(enabled) else math.nan,
        # where the controller switches off for the rest of the horizon (Fig. 9's "steady state")
        "steady_from_s": (int(on[-1]) + 1) * period_s if len(on) and on[-1] < len(enabled) - 1 else
        (0.0 if not len(on) else math.nan),
        "dead_zone_entries": int(np.count_nonzero(inside[1:] & ~inside[:-1])),
        "reactivations": int(np.count_nonzero(enabled[1:] & ~enabled[:-1])),
        "control_effort": float(np.sum(np.abs(inputs)) * task.sample_period),
        "overshoot_pct": float(max(0.0, np.max((positions - step) * np.sign(step))) / abs(step) * 100.0),
        "d1": task.d1, "d2": task.d2, "dead_zone": task.dead_zone, "switching_bound": task.switching_bound,
        "disable_bound": task.disable_bound, "k_pwm": task.k_pwm,
        "final_error_over_d1": final / task.d1,
        "step": step,
    }
    band = 0.02 * abs(step)
    far = np.flatnonzero(np.abs(error) > band)
    metrics["settling_2pct_s"] = float(t[far[-1]]) if len(far) and far[-1] < len(t) - 1 else (0.0 if not len(far) else math.nan)
    artifacts = {}
    if not is_draw(instance.name):
        # the response, and the displacement table the controllers used (Fig. 6), for the figures
        artifacts = {"t": t, "position": positions, "reference": reference, "inputs": inputs, **table_artifacts(instance)}
    return Verification(verified=bool(valid), objective=final, primal_residual=0.0 if valid else 1.0,
                        metrics=metrics, artifacts=artifacts)


def table_artifacts(instance: Instance) -> dict:
    """The displacement table the controllers use (Fig. 6) as arrays, for the figures."""
    d = _design(instance)
    controller = {**CHOICES, **instance.data["controller"]}
    return {"table_widths_ms": d["widths"] * d["sample"] * 1e3, "table": d["table"], "table_seen": d["table_seen"],
            "table_first_plastic": np.array(d["usable"][0]), "table_d1_d2": np.array([d["d1"], d["d2"]]),
            "pulse_height": np.array(float(controller["pulse_height"])),
            "displacement_read": np.array(str(controller["displacement_read"]))}


def motion(instance: Instance, formulation: str, x: np.ndarray) -> None:
    return None


def score_motion(instance: Instance, formulation: str, x: np.ndarray, trajectory) -> dict:
    return {}


def derive(frame):
    """``metric_improvement_vs_pid_impulse`` and ``metric_improvement_vs_dead_zone_only``:
    the tail error (largest |e| over the last third of the horizon: a limit cycle's
    amplitude, a settled loop's final error) of the ``pid-impulse`` (``dead-zone-only``)
    row of the same instance, settings and smoother over this row's."""
    mine = frame["problem"] == NAME
    if "metric_tail_error" not in frame or not mine.any():
        return frame
    keys = ["instance", "settings", "smoother", "repeat"]
    for backend in ("pid-impulse", "dead-zone-only"):
        base = frame[mine & (frame["backend"] == backend)].drop_duplicates(keys).set_index(keys)["metric_tail_error"]
        reference = base.reindex(pd_index(frame.loc[mine, keys])).to_numpy()
        column = f"metric_improvement_vs_{backend.replace('-', '_')}"
        frame.loc[mine, column] = reference / frame.loc[mine, "metric_tail_error"].to_numpy()
    return frame


def pd_index(frame):
    import pandas as pd

    return pd.MultiIndex.from_frame(frame)
