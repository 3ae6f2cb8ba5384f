"""How a walk walked (ROS-free): its speed over time, its steps' timing, its longest stance without a
step, and the speed of the middle third of its way. ``walk`` and ``sim`` report them alike in
summary.json and draw them in the same panel (speed_panel), so that a slow phase shows at a glance.
"""

from __future__ import annotations

import numpy as np

from ..core.model.contact_state import GROUND_HEIGHT

SPEED_WINDOW_S = 1.0
"""The speed over time is the CoM's planar displacement over this window, centred [s]: a step's
sway, side to side within a second, then does not hide the walk's pace."""


def reached_time(times, distances, yaw_errors, goal_tolerance: float, yaw_tolerance: float,
                 reached: bool) -> float | None:
    """The time from which a walk that reached its goal stayed within the tolerances (the start of
    its last run of samples within them); None for a walk that did not reach it."""
    if not reached or not len(times):
        return None
    inside = [d <= goal_tolerance and y <= yaw_tolerance for d, y in zip(distances, yaw_errors)]
    k = len(inside)
    while k > 0 and inside[k - 1]:
        k -= 1
    return float(times[min(k, len(times) - 1)])


def longest_stance(touchdown_times, t_start: float, t_end: float) -> dict:
    """The longest time without a touchdown between the walk's start and `t_end` (the goal reached,
    or the walk's end): from the start to the first touchdown, between two, or from the last to the
    end. {"s": its length, "from_s", "to_s"}."""
    events = [t_start] + sorted(t for t in touchdown_times if t_start <= t <= t_end) + [t_end]
    gaps = np.diff(events)
    k = int(np.argmax(gaps)) if len(gaps) else 0
    return {"s": float(gaps[k]) if len(gaps) else 0.0, "from_s": float(events[k]), "to_s": float(events[k + 1])}


def planar_speed(times, xy, window: float = SPEED_WINDOW_S) -> np.ndarray:
    """The planar speed at each sample: the displacement of `xy` (T, 2) over `window`, centred, cut at
    the ends of the record [m/s]."""
    t, xy = np.asarray(times, dtype=float), np.asarray(xy, dtype=float)
    speed = np.zeros(len(t))
    for k in range(len(t)):
        a = int(np.searchsorted(t, t[k] - window / 2, side="left"))
        b = int(np.searchsorted(t, t[k] + window / 2, side="right")) - 1
        if b > a:
            speed[k] = float(np.linalg.norm(xy[b] - xy[a]) / (t[b] - t[a]))
    return speed


def middle_third_speed(times, xy, start_xy, goal_xy) -> float | None:
    """The mean speed over the middle third of the way to the goal: the time from when the progress
    along the start-to-goal line first reaches a third of its length to when it first reaches two
    thirds (the 3 m walk's middle metre); None for a goal within 0.1 m (a turn in place) or a walk
    that did not get two thirds of the way."""
    start, goal = np.asarray(start_xy, dtype=float), np.asarray(goal_xy, dtype=float)
    length = float(np.linalg.norm(goal - start))
    if length < 0.1:
        return None
    progress = (np.asarray(xy, dtype=float) - start) @ ((goal - start) / length)
    passed = [int(np.argmax(progress >= f * length)) if np.any(progress >= f * length) else None
              for f in (1 / 3, 2 / 3)]
    if passed[1] is None or times[passed[1]] <= times[passed[0]]:
        return None
    return float(length / 3 / (times[passed[1]] - times[passed[0]]))


def swing_spans(times, heights, feet_index: dict) -> dict:
    """Each foot's stretches off the ground, [(from, to)] in time: where its highest point is at
    GROUND_HEIGHT or higher (contact_state.touchdowns' 'up'). `heights` are the points' heights (T, n_c)."""
    t = np.asarray(times, dtype=float)
    out = {}
    for foot, idx in feet_index.items():
        up = np.asarray(heights)[:, idx].max(axis=1) >= GROUND_HEIGHT
        spans, begin = [], None
        for k, u in enumerate(up):
            if u and begin is None:
                begin = t[k]
            elif not u and begin is not None:
                spans.append((float(begin), float(t[k])))
                begin = None
        if begin is not None:
            spans.append((float(begin), float(t[-1])))
        out[foot] = spans
    return out


def gait_summary(times, com_xy, centroid_xy, goal_xy, touchdown_times, t_end: float,
                 target_speed: float) -> dict:
    """summary.json's gait fields: the longest stance without a step (to the goal reached or the
    walk's end), the middle third's speed, the speed over time's median and its target."""
    t = np.asarray(times, dtype=float)
    stance = longest_stance(touchdown_times, float(t[0]), t_end)
    speed = planar_speed(t, com_xy)
    walking = speed[t <= t_end]
    return {"longest_stance_without_step_s": stance["s"], "longest_stance_from_s": stance["from_s"],
            "longest_stance_to_s": stance["to_s"],
            "middle_third_speed_m_s": middle_third_speed(t, centroid_xy, centroid_xy[0], goal_xy),
            "com_speed_median_m_s": float(np.median(walking)) if len(walking) else 0.0,
            "target_com_speed_m_s": target_speed}


def speed_panel(ax, times, com_xy, target_speed: float, touchdowns: list[dict], swings: dict,
                colors: dict, t_end: float | None = None) -> None:
    """The CoM's planar speed over time beside its target, each foot's swings as bars under it and its
    touchdowns as ticks; the walk's longest stance without a step shaded."""
    t = np.asarray(times, dtype=float)
    speed = planar_speed(t, com_xy)
    ax.plot(t, speed, "k-", lw=1.2, label=f"CoM speed ({SPEED_WINDOW_S:g} s window)")
    ax.axhline(target_speed, color="g", ls="--", lw=1, label="targets.com_speed")
    top = max(float(speed.max()) if len(speed) else 0.0, target_speed) * 1.15 + 1e-3
    bar = 0.06 * top
    for row, (foot, spans) in enumerate(swings.items()):
        y = -(row + 1) * 1.4 * bar
        ax.broken_barh([(a, b - a) for a, b in spans], (y, bar), color=colors[foot], label=f"{foot} swing")
        for td in touchdowns:
            if td["foot"] == foot:
                ax.plot([td["t"]], [y + bar / 2], "|", color="k", ms=8)
    end = float(t[-1]) if t_end is None else t_end
    stance = longest_stance([td["t"] for td in touchdowns], float(t[0]) if len(t) else 0.0, end)
    ax.axvspan(stance["from_s"], stance["to_s"], color="orange", alpha=0.15,
               label=f"longest stance without a step, {stance['s']:.1f} s")
    ax.set_ylim(-(len(swings) + 0.6) * 1.4 * bar, top)
    ax.set(xlabel="time [s]", ylabel="speed [m/s]", title="speed and steps over time")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
