"""The gait's figures (apps/gait_figures.py) against walks whose pace and steps are known by hand."""

import numpy as np
import pytest

from dcc_planner_ros.apps.gait_figures import (longest_stance, middle_third_speed, planar_speed,
                                               reached_time, swing_spans)
from dcc_planner_ros.core.model.contact_state import GROUND_HEIGHT


def test_the_speed_over_time_is_the_pace_of_a_straight_walk_with_a_sway():
    t = np.arange(0.0, 10.0, 0.1)
    # 0.12 m/s ahead, and a sway of 2 cm side to side with each step (1 s a step, 2 s a stride)
    xy = np.stack([0.12 * t, 0.02 * np.sin(np.pi * t)], axis=1)
    speed = planar_speed(t, xy, window=2.0)
    inner = (t > 1.0) & (t < 9.0)
    assert speed[inner] == pytest.approx(0.12, abs=1e-3)


def test_the_middle_third_of_a_3_m_walk_is_its_middle_metre():
    # 1 m at 0.1 m/s, the middle metre at 0.2 m/s, the last at 0.05 m/s
    t = np.arange(0.0, 35.0 + 1e-9, 0.1)
    x = np.interp(t, [0.0, 10.0, 15.0, 35.0], [0.0, 1.0, 2.0, 3.0])
    xy = np.stack([x, np.zeros_like(x)], axis=1)
    assert middle_third_speed(t, xy, (0.0, 0.0), (3.0, 0.0)) == pytest.approx(0.2, rel=0.03)
    # a goal under the feet (a turn in place) has no way to speak of; a walk two thirds short, no middle
    assert middle_third_speed(t, xy, (0.0, 0.0), (0.05, 0.0)) is None
    assert middle_third_speed(t, xy, (0.0, 0.0), (10.0, 0.0)) is None


def test_the_longest_stance_counts_from_the_start_and_to_the_goal():
    assert longest_stance([1.0, 2.0, 5.5], 0.0, 6.0) == {"s": 3.5, "from_s": 2.0, "to_s": 5.5}
    # standing 4 s before the goal is reached after the last touchdown is a stance without a step too
    assert longest_stance([1.0, 2.0], 0.0, 6.0)["s"] == pytest.approx(4.0)
    # touchdowns after the goal was reached do not shorten it
    assert longest_stance([1.0, 7.0], 0.0, 5.0)["s"] == pytest.approx(4.0)
    assert longest_stance([], 0.0, 3.0)["s"] == pytest.approx(3.0)


def test_the_swings_are_the_spans_with_every_point_of_a_foot_off_the_ground():
    t = np.arange(0.0, 2.0, 0.1)
    heights = np.zeros((len(t), 8))
    heights[3:7, 0:4] = 0.02                  # the left foot swings from 0.3 s to 0.7 s
    heights[12:, 4:8] = 0.02                  # the right one from 1.2 s to the end
    heights[15, 0] = 0.5 * GROUND_HEIGHT      # a point under the threshold is on the ground
    spans = swing_spans(t, heights, {"left": [0, 1, 2, 3], "right": [4, 5, 6, 7]})
    assert spans["left"] == [pytest.approx((0.3, 0.7))]
    assert spans["right"] == [pytest.approx((1.2, 1.9))]


def test_the_goal_is_reached_when_the_last_run_within_the_tolerances_began():
    t = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2]
    d = [0.3, 0.04, 0.08, 0.04, 0.03, 0.02]
    yaw = [0.0] * 6
    assert reached_time(t, d, yaw, 0.05, 0.1, True) == pytest.approx(0.8)
    assert reached_time(t, d, yaw, 0.05, 0.1, False) is None
