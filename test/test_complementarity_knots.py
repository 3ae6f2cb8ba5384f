"""Each normal complementarity variant, as discretized in the whole-body problem, keeps a loaded
contact point on the ground over one interval, the horizon's last included; an unloaded one may lift.

Read at an interval's start, the classical (9) and hyperbolic (21) conditions left the last knot's
state free: every classical and hyperbolic plan of a walk lifted both feet 1 cm at the last knot
with the weight still on them (complementarity.STATE_AT_INTERVAL_END).
"""

import numpy as np
import pytest

from dcc_planner_ros.complementarity import STATE_AT_INTERVAL_END
from dcc_planner_ros.ocp import DCCProblem, References
from dcc_planner_ros.planner_state import standing_state

LIFT = 0.01      # m, over one interval


@pytest.mark.parametrize("kind", ["dcc", "hyperbolic", "classical"])
def test_a_loaded_point_cannot_leave_the_ground_in_one_interval(icub, icub_settings, icub_symbolic, kind):
    # a two-knot horizon, CasADi's own derivatives: nothing to compile; the interval is the last one
    settings = icub_settings.replace(**{"contact.normal": kind, "horizon.knots": 2,
                                        "solver.derivatives": "casadi"})
    P = DCCProblem(icub, settings, icub_symbolic)
    X, U = P.X, P.U
    chi = standing_state(P)
    f = X.get_np(chi, "f")
    assert f[2].min() > 10.0, "every point carries load standing"
    refs = References(centroid_target=X.get_np(chi, "p")[:2].mean(axis=1), foot_yaw=0.0,
                      com_velocity=np.zeros(3), travel_yaw=0.0, frame_rotation=np.eye(3))
    n_comp = P.nc
    ub = P.g_block_ub[-n_comp:]

    def comp_rows(point, unload):
        """The interval's normal-complementarity rows when `point` rises LIFT during it."""
        x0 = chi.copy()
        f0 = X.get_np(x0, "f").copy()
        if unload:
            f0[:, point] = 0.0
            X.set_np(x0, "f", f0)
        u = np.zeros(P.nu)
        up = U.get_np(u, "u_p").copy()
        up[2, point] = LIFT / P.dt
        U.set_np(u, "u_p", up)
        x1 = x0.copy()
        p1 = X.get_np(x1, "p").copy()
        p1[2, point] += LIFT
        X.set_np(x1, "p", p1)
        g, _ = P.interval(x0, u, x1, refs.vector(), P.frame_weights[-1])
        return np.asarray(g).ravel()[-n_comp:]

    loaded = comp_rows(0, unload=False)
    assert loaded[0] > ub[0] + 1e-3, f"{kind}: a point carrying {f[2, 0]:.0f} N lifted {LIFT} m in one interval"
    assert np.all(loaded[1:] <= ub[1:] + 1e-9), "the points that stay down satisfy their condition"
    unloaded = comp_rows(0, unload=True)
    assert unloaded[0] <= ub[0] + 1e-9, f"{kind}: an unloaded point may lift"
    # which state the condition reads (the interval's end for the classical and hyperbolic variants)
    assert STATE_AT_INTERVAL_END[kind] == (kind != "dcc")
