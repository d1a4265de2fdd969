"""The report's verdict rules and target scoring on made-up rows (the report's runs are too slow for tests)."""
import pytest

from hydraulic_vsc.analysis import report, report_figures as figures
from hydraulic_vsc.analysis.report_figures import NOT_COMPARABLE, NOT_REPRODUCED, REPRODUCED, FigureRuns


def figure(values, metric="reaching_time_s", axis="controller.K_sigma", gains=(1.0, 2.0, 3.0)):
    rows = [{axis: g, metric: v, "status": "ok"} for g, v in zip(gains, values)]
    return FigureRuns(rows, axis, runner=None, name="fig", form="rate")


@pytest.mark.parametrize("values, rising, verdict", [
    ([0.9, 0.7, 0.5], False, REPRODUCED),
    ([0.9, 0.95, 0.5], False, NOT_REPRODUCED),
    ([0.5, 0.7, 0.9], True, REPRODUCED),
    ([None, 0.7, 0.5], False, NOT_COMPARABLE),
])
def test_trend(values, rising, verdict):
    assert figures.trend("reaching_time_s", rising, "T_r")(figure(values))[0] == verdict


def test_trend_is_sorted_by_the_setting_not_by_the_scenario_order():
    f = figure([0.5, 0.7, 0.9], gains=(3.0, 2.0, 1.0))   # the paper lists K_p from high to low
    assert figures.trend("reaching_time_s", False, "T_r")(f)[0] == REPRODUCED


def test_a_rising_ripple_below_the_floor_is_no_chattering():
    f = figure([0.001, 0.002, 0.003], metric="chattering_rms_N")
    verdict, evidence = figures.CHATTER_RISES(f)
    assert verdict == NOT_REPRODUCED and "none to speak of" in evidence
    assert figures.CHATTER_RISES(figure([2.0, 5.0, 9.0], metric="chattering_rms_N"))[0] == REPRODUCED


def test_near_uses_the_chosen_row_and_band():
    f = figure([1.3, 0.8, 0.5])
    assert figures.near("reaching_time_s", figures.first, 1.2, 0.9, 1.5, "T_r")(f)[0] == REPRODUCED
    assert figures.near("reaching_time_s", figures.last, 1.2, 0.9, 1.5, "T_r")(f)[0] == NOT_REPRODUCED


def test_compare_against_another_figure():
    class Runner:
        def __call__(self, name):
            assert name == "fig2-rate"
            return None, [{"reaching_time_s": 1.2}], None
    f = FigureRuns([{"reaching_time_s": 0.8}], "", Runner(), "fig4-rate", "rate")
    assert figures.compare("reaching_time_s", 2, lambda a, b: a < b, "T_r", "")(f)[0] == REPRODUCED


def test_targets_and_the_best_run():
    good = {"status": "ok", "reaching_time_s": 0.5, "overshoot_pct": 5.0, "steady_state_error_N": 1.0,
            "chattering_rms_N": 0.5}
    late = {**good, "reaching_time_s": 1.3}
    never = {**good, "reaching_time_s": None}
    wild = {**good, "overshoot_pct": 900.0, "steady_state_error_N": 1e4}
    assert report.violations(good) == []
    assert report.violations(late) == [("reaching_time_s", 1.3)]
    assert report.violations(never) == [("reaching_time_s", None)]
    assert report.violations({"status": "failed"}) == [("run", "failed")]
    assert min([wild, never, late, good], key=report.badness) is good
    assert min([wild, never, late], key=report.badness) is late


def test_section_10_scores_each_goal_from_its_measurement():
    """The goals' verdicts on made-up facts: each row met or not by its own bound, 'never' for no recovery."""
    import math
    from hydraulic_vsc.analysis import adaptive_report as ar
    mc = {"robustness-rig-adaptive": (98, 100, 0.0, 1.0), "robustness-rig-adaptive-noise": (94, 100, 0.3, 0.9),
          "robustness-rig-adaptive, jacobi": (95, 100, 0.0, 1.0),
          "robustness-rig-adaptive-noise, jacobi": (96, 100, 0.3, 0.9),
          "robustness-wide-adaptive": (90, 100, 0.0, 1.0), "robustness-wide-adaptive-noise": (89, 100, 0.3, 0.8)}
    facts = {"adaptive_mc": mc, "adaptive_cases": [("design model", True)],
             "adaptive_change": ([0.9, 1.0, 0.5, None], [1.5, math.inf])}
    met = [ok for _, _, ok in ar.goal_rows(facts)]
    assert met == [True, False, True, False, True, False, False, True]
    rows = ar.goal_rows(facts)
    assert "never" in rows[5][1] and "never" in rows[6][1]
