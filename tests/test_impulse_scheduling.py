"""van Duin et al.: LuGre friction, the displacement table and the impulse controllers."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from ocsuite import registry
from ocsuite.benchmarks.cli import main
from ocsuite.problems.friction import lugre as friction
from ocsuite.problems.friction import impulse_scheduling as im
from ocsuite.problems.instances import bundled_file, load_instance_file

FILE = bundled_file("impulse_scheduling.toml")


@pytest.fixture(scope="module")
def tasks():
    return {inst.name: inst for inst in load_instance_file(FILE)}


def test_paper_parameters():
    p = friction.LuGreParams.from_paper()
    assert (p.F_s, p.F_C, p.sigma_0, p.sigma_1, p.F_v, p.v_s, p.v_d, p.mass) == (2, 1, 4.5e5, 12000, 0.4, 0.001, 0.0004, 1)


@pytest.mark.slow
@pytest.mark.parametrize("width", [0.001, 0.0025, 0.006])
def test_pulse_displacement_matches_radau(width):
    fast = friction.pulse_displacement(width, 3.0, settle_s=0.1)  # Radau restarts every sample: 0.1 s, not REST_S
    inputs = friction.pulse_inputs(width, 3.0, settle_s=0.1)
    reference = friction.simulate_inputs_radau(inputs)[-1, 0]
    assert fast == pytest.approx(reference, rel=1e-5)
    assert fast > 0


def test_closed_loop_trace_matches_radau(tasks):
    inst = tasks["paper-step"]
    built = registry.get_backend("pid-impulse").build(im.build(inst, "closed-loop"), "default")
    data = im.data(inst, "closed-loop")
    decisions = built.solve(data).x.reshape(-1, 3)[:4]  # the first 40 ms: the approach and the first pulses
    positions, inputs = im.replay(inst, decisions, data.reference)
    radau = friction.simulate_inputs_radau(inputs, sample_period=im.build(inst, "closed-loop").sample_period)[1:, 0]
    # documented bound: within 1e-9 rad (0.0001% of the step) sample by sample
    assert np.max(np.abs(positions - radau)) < 1e-9


def test_displacement_table_and_derived_bounds(tasks):
    task = im.build(tasks["paper-step"], "closed-loop")
    design = im._design(tasks["paper-step"])
    assert np.all(np.diff(task.table) > 0)  # wider pulses move further (Fig. 6)
    first = task.usable[0]
    # d1: the first width that keeps more than half of its peak displacement at rest (Sec. 3.1)
    assert design["table"][first] > 0.5 * design["table_peak"][first]
    assert all(design["table"][k] <= 0.5 * design["table_peak"][k] for k in range(first))
    assert task.widths[first] * task.sample_period == pytest.approx(0.001)  # |f_p| = 3 on the printed 1 ms grid
    assert task.d1 == task.table[first] and task.d2 == task.table[task.usable[1]]
    assert task.dead_zone == pytest.approx((task.d2 - task.d1) / 2)  # eq. 11
    assert task.switching_bound == pytest.approx(0.95 * task.d1 / 2)  # eq. 10
    # the slow pre-sliding pole: when the next pulse is decided the d1 pulse has not come back yet
    assert design["table_seen"][first] > 1.2 * task.d1


def test_pulse_response_is_at_rest_only_after_the_slow_pole_decays():
    """sigma_1 / sigma_0 = 26.7 ms: 0.1 s after a pulse the mass is still creeping back."""
    after_01 = friction.pulse_displacement(0.0015, 3.0, settle_s=0.1)
    rest = friction.pulse_displacement(0.0015, 3.0)
    later = friction.pulse_displacement(0.0015, 3.0, settle_s=2.0)
    assert after_01 - rest > 5e-3 * rest  # 6.891e-6 against 6.828e-6
    assert abs(later - rest) < 1e-9 * rest
    response = friction.pulse_response(0.0015, 3.0, 0.01)
    assert response.rest == pytest.approx(rest) and response.peak > response.seen > response.rest
    assert response.plastic and not friction.pulse_response(0.0005, 3.0, 0.01).plastic


def test_mean_peak_to_peak_counts_turning_points():
    levels = np.array([5.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0])  # a transient, then a cycle of amplitude 1
    assert im.mean_peak_to_peak(levels, 0.1) == pytest.approx(1.0)
    assert im.mean_peak_to_peak(np.array([0.0, 2.0, 0.0, 1.0, 0.0]), 0.1) == pytest.approx(1.5)
    assert im.mean_peak_to_peak(np.linspace(0, 1, 9), 0.1) == 0.0  # no oscillation
    assert im.mean_peak_to_peak(np.array([0.0, 0.05, 0.0, 0.05]), 0.1) == 0.0  # below the threshold


def run(inst, backend):
    built = registry.get_backend(backend).build(im.build(inst, "closed-loop"), "default")
    data = im.data(inst, "closed-loop")
    result = built.solve(data)
    return result, im.verify(inst, "closed-loop", result.x, data)


def test_standard_controller_limit_cycles_at_about_d1(tasks):
    _, check = run(tasks["paper-step"], "pid-impulse")
    m = check.metrics
    assert check.verified
    assert 0.5 * m["d1"] <= m["limit_cycle_pp"] <= 3.0 * m["d1"]
    assert not math.isnan(m["tail_error"]) and m["pulses"] == 50


def test_limit_cycle_offset_ends_in_its_dead_zone_more_accurately(tasks):
    _, standard = run(tasks["paper-step"], "pid-impulse")
    _, offset = run(tasks["paper-step"], "limit-cycle-offset")
    assert offset.verified and offset.metrics["in_dead_zone"]
    assert offset.metrics["tail_error"] <= offset.metrics["dead_zone"]
    assert standard.metrics["tail_error"] >= 2.0 * offset.metrics["tail_error"]
    assert offset.metrics["pulses"] < standard.metrics["pulses"]


@pytest.mark.parametrize("backend", ["optimal-schedule-dp", "optimal-schedule-highs"])
def test_schedules_give_valid_decisions(tasks, backend):
    # the first 0.1 s: the integer program is solved every 10 ms period (about 0.5 s each)
    inst = dataclasses.replace(tasks["paper-step"], data={**tasks["paper-step"].data, "horizon_s": 0.1})
    result, check = run(inst, backend)
    assert check.verified and result.status == "optimal"
    decisions = result.x.reshape(-1, 3)
    assert set(np.unique(decisions[:, 2])) <= {0.0, 1.0}
    widths = decisions[decisions[:, 0] > 0, 0]
    assert np.all(np.isin(widths, im.build(tasks["paper-step"], "closed-loop").widths))


def test_verification_rejects_decisions_off_the_grid(tasks):
    inst = tasks["paper-step"]
    result, _ = run(inst, "pid-impulse")
    bad = result.x.reshape(-1, 3).copy()
    bad[0, 0] = 0.5
    assert not im.verify(inst, "closed-loop", bad.reshape(-1)).verified


def test_monte_carlo_draws_are_seeded_and_perturb_the_plant(tasks):
    draws = [tasks[f"monte-carlo-small/draw={k:04d}"] for k in range(20)]
    again = {i.name: i for i in load_instance_file(FILE)}
    assert all(again[d.name].data == d.data for d in draws)
    values = np.array([d.data["plant"]["F_s"] for d in draws])
    assert np.all(np.abs(values / 2.0 - 1) <= 0.1) and values.std() > 0
    assert len({d.data["step"] for d in draws}) == 20


GOOD = FILE.read_text()


@pytest.mark.parametrize("change, expected", [
    (("width_increment_s = 0.00025", "width_increment_s = 0.0"), "controller.width_increment_s: expected a positive width increment"),
    (("width_increment_s = 0.00025", "width_increment_s = 0.0001"), "finer width grid than the sampling allows"),
    (("pulse_height = 3.0", "pulse_height = 2.0"), "controller.pulse_height: expected a pulse height above the static friction"),
    (("sigma_1 = 12000.0", "sigma_1 = -12000.0"), "plant.sigma_1: expected a positive value"),
    (("F_v = 0.4", "F_v = -0.4"), "plant.F_v: expected a non-negative value"),
])
def test_bad_impulse_data_is_refused(tmp_path, capsys, change, expected):
    bad = tmp_path / "bad.toml"
    assert change[0] in GOOD
    bad.write_text(GOOD.replace(*change, 1))
    code = main(["run", "--problem-file", str(bad), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert expected in err and str(bad) in err
    assert not (tmp_path / "run").exists()


def test_model_argument_errors():
    with pytest.raises(ValueError, match="^width_s:"):
        friction.pulse_displacement(0.0007, 3.0)
    with pytest.raises(ValueError, match="^sigma_0:"):
        friction.LuGreParams(sigma_0=0.0)


@pytest.mark.slow
def test_offset_pulses_count_what_eq9_widened(tasks):
    """metric_offset_pulses equals the pulses the limit-cycle offset widened (counted inside
    its rule), and dead-zone-only differs from it exactly where eq. 9 acted."""
    from ocsuite.problems.friction import controllers

    from ocsuite.problems.friction.experiments import variant

    fine = variant(tasks["paper-step"], controller={"width_increment_s": 0.00025, "sample_rate_hz": 4000.0})
    for inst in (fine, tasks["paper-step"], tasks["step-0.0003"], tasks["monte-carlo-small/draw=0003"]):
        task, data = im.build(inst, "closed-loop"), im.data(inst, "closed-loop")
        widened = []

        def counting(task, error, state):
            width, sign, enabled = controllers.limit_cycle_offset_rule(task, error, state)
            widened.append(bool(enabled and sign and width > controllers._quantised_width(task, error)))
            return width, sign, enabled

        offset = controllers._Loop(task, counting).solve(data)
        metrics = im.verify(inst, "closed-loop", offset.x, data).metrics
        assert metrics["offset_pulses"] == sum(widened)
        _, ablation = run(inst, "dead-zone-only")
        same = np.array_equal(offset.x, run(inst, "dead-zone-only")[0].x)
        assert same == (sum(widened) == 0) and ablation.verified
    # on a 0.25 ms grid eq. 9's band is not empty and it widens pulses; on the printed 1 ms
    # grid d2 - d1 > d1 and the band is empty
    assert im.verify(fine, "closed-loop", run(fine, "limit-cycle-offset")[0].x,
                     im.data(fine, "closed-loop")).metrics["offset_pulses"] >= 1


@pytest.mark.parametrize("reading, factor", [("band", 0.5), ("full-width", 1.0)])
def test_the_controller_switches_off_where_its_reading_of_the_dead_zone_says(tasks, reading, factor):
    """Sec. 3.3's "disables itself when within ... 'dead-zone'": off exactly while the error it
    sees is below dead zone / 2 (the band of eq. 12, the default) or below the dead zone
    (the full-width reading); the verification's ``in_dead_zone`` uses the same bound."""
    from ocsuite.problems.friction.experiments import variant

    inst = variant(tasks["paper-step"], controller={"dead_zone_reading": reading})
    task = im.build(inst, "closed-loop")
    assert task.disable_bound == pytest.approx(factor * task.dead_zone)
    data = im.data(inst, "closed-loop")
    task.reset(data.reference)
    seen, enabled = [], []
    for _ in range(task.periods):
        error = task.error()
        width, sign, on = controllers_rule("limit-cycle-offset")(task, error, {})
        task.apply(width, sign, on)
        seen.append(abs(error))
        enabled.append(on)
    seen, enabled = np.array(seen), np.array(enabled)
    assert (~enabled).any() and np.all((seen < task.disable_bound) == ~enabled)
    result, check = run(inst, "limit-cycle-offset")
    assert check.metrics["in_dead_zone"] == (check.metrics["final_error"] < task.disable_bound)
    assert check.metrics["disable_bound"] == task.disable_bound


def controllers_rule(name):
    from ocsuite.problems.friction import controllers

    return {b.name: b for b in controllers.BACKENDS}[name].rule


def test_k_pwm_by_the_eq8_procedure_leaves_the_smallest_worst_error():
    """Sec. 2.3: the gain starts from eq. 8 and is adjusted until one pulse, for an error equal
    to each plastic width's displacement, leaves as little as practical."""
    c = {**im.CHOICES, "sample_rate_hz": 2000.0, "impulse_period_s": 0.01, "width_increment_s": 0.001,
         "pulse_height": 3.0, "k_pwm": "eq8", "kp": 1000.0, "ki": 1000.0, "kd": 100.0}
    d = im.design(tuple(sorted(c.items())))
    p = friction.LuGreParams.from_paper()

    def left(gain):
        worst = 0.0
        for i in d["usable"]:
            e = d["table"][i]
            w = im.eq6_width(e, gain, 3.0, d["period"], d["increment"], d["min_width"])
            worst = max(worst, abs(e - d["table"][list(d["widths"]).index(w)]) / e)
        return worst

    start = math.sqrt(2 * p.mass * p.F_C * d["d1"] / (3.0 * (3.0 - p.F_C))) * 3.0 / (d["d1"] * 0.01)
    assert d["k_pwm"] > 0 and left(d["k_pwm"]) <= left(start) + 1e-12
    assert all(left(d["k_pwm"]) <= left(start * 2.0 ** (k / 4)) + 1e-12 for k in range(-16, 17))
    assert im.design(tuple(sorted({**c, "k_pwm": 5000.0}.items())))["k_pwm"] == 5000.0  # a number is used as given


def test_the_paper_implied_instance_is_the_fit_s_best_configuration(tasks):
    """``paper-implied-step`` takes its choices from the committed fit (paper_implied.csv)."""
    from ocsuite.problems.friction import fit

    best = fit.best()
    inst = tasks["paper-implied-step"]
    c = inst.data["controller"]
    assert inst.data["step"] == pytest.approx(float(best["step"]))
    for key in ("pulse_height", "kp", "ki", "kd", "plastic_fraction"):
        assert c[key] == pytest.approx(float(best[key])), key
    assert str(c["k_pwm"]) == str(best["k_pwm"]) and c["displacement_read"] == best["displacement_read"]
    # the printed values stay as printed
    assert (c["sample_rate_hz"], c["impulse_period_s"], c["width_increment_s"]) == (2000.0, 0.01, 0.001)


def test_the_fit_scores_outcomes_and_finds_conflicts():
    from ocsuite.problems.friction import fit

    row = fit.score({"pulse_height": 3.0, "k_pwm": "eq8", "kp": 1000.0, "ki": 1000.0, "kd": 100.0,
                     "displacement_read": "rest", "plastic_fraction": 0.5, "step": 0.001})
    # the printed configuration: d2 - d1 = 4.1 d1 on the 1 ms grid, so Sec. 3.2 is not reproduced
    assert row["ok: Sec. 3.2: d2 - d1 < d1"] is False and row["residual: Sec. 3.2: d2 - d1 < d1"] == pytest.approx(3.113, rel=1e-3)
    assert 0 <= row["reproduced"] <= 9
    table = pd.DataFrame([{"ok: a": True, "ok: b": False, "ok: c": True}, {"ok: a": False, "ok: b": True, "ok: c": True}])
    assert fit.conflicts(table) == [("a", "b")]
