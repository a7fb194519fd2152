"""Thesis Table 6.4 reproduced by the batch runner (AUTO, the thesis's Chapter 6 heuristic, 600 s each):
electrical power within +-30 % of the thesis's. Batch runs are deterministic, so this is a regression test
of the whole closed loop: plant, autopilot, sensor models, estimator and controller."""
import pytest

from kite_tools.batch import run

ROWS = [('thesis-6.2', 70), ('thesis-6.4c', 80), ('thesis-6.5b', 37), ('thesis-6.5e', 121)]  # elec W


@pytest.mark.parametrize('scenario,thesis_elec_w', ROWS)
def test_table_6_4_row_within_30_percent_of_the_thesis(scenario, thesis_elec_w):
    s = run(scenario, 600.0).summary
    assert s['cycles'] >= 2, s
    assert s['crashed'] is False, s
    ratio = s['mean_elec_power_w'] / thesis_elec_w
    assert 0.7 <= ratio <= 1.3, f"{scenario}: {s['mean_elec_power_w']:.1f} W against the thesis's {thesis_elec_w} W"
