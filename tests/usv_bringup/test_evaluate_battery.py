"""evaluate.battery_figures: energy used from the battery topic, recharges, min SoC."""

from __future__ import annotations

import pytest

from usv_bringup.evaluate import battery_figures


def test_energy_is_the_integral_of_delivered_power_and_recharges_do_not_subtract():
    # 30 W for 120 s (1 Wh), a recharge (SoC jumps up), 30 W for 120 s more.
    samples = [(float(t), 15.0, -2.0, 0.9 - 0.001 * t) for t in range(0, 121)]
    samples += [(float(t), 16.5, -30.0 / 16.5, 1.0) for t in range(121, 242)]
    fig = battery_figures(samples, done_t=60.0)
    assert fig["energy_used_wh"] == pytest.approx(2.0 * 241.0 / 240.0, rel=1e-3)
    assert fig["energy_to_done_wh"] == pytest.approx(0.5, rel=1e-6)
    assert fig["min_soc"] == pytest.approx(0.9 - 0.12)
    assert fig["battery_samples"] == 242


def test_no_battery_topic_gives_none_and_gaps_are_held_at_most_a_second():
    assert battery_figures([])["energy_used_wh"] is None
    fig = battery_figures([(0.0, 15.0, -2.0, 0.5), (100.0, 15.0, -2.0, 0.4)])
    assert fig["energy_used_wh"] == pytest.approx(30.0 * 1.0 / 3600.0)
