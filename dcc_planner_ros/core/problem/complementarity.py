"""Contact complementarity, written once for the toy problem and the humanoid.

Normal complementarity (one of three variants of the report) relates a
contact point's height ``h(p)`` above the ground and the normal force
``n(p)^T f``; planar complementarity keeps a point from sliding while it is on
the ground. Each function returns CasADi expressions with their bounds,
``(g, lower, upper)``, so the caller adds ``lower <= g <= upper`` to its NLP.

The ground is a :class:`Terrain`: ``h(p)`` and ``n(p)`` as functions of the
point, so that a sloped or stepped plane can replace the flat default.
"""

from __future__ import annotations

from dataclasses import dataclass
import casadi as ca
import numpy as np



@dataclass(frozen=True)
class Terrain:
    """Flat ground z = 0: h(p) = p_z, n = e3, t = [e1 e2] (the report's notation)."""

    def height(self, p):
        """h(p): signed distance of a point above the ground [m]."""
        return p[2]

    def normal(self, p):
        """n(p): the ground's unit normal at the point."""
        return ca.DM([0.0, 0.0, 1.0])


FLAT = Terrain()


# Which state an interval's normal condition reads in the discretized problem (multiple shooting,
# forward Euler dynamics). DCC (14) bounds the rate of h n^T f and reads the interval's start, as
# the dynamics do. The classical (9) and hyperbolic (21)-(22) conditions read the interval's end
# (the hyperbolic one is then backward Euler in the force, which suits its stiff gain K_fz dt = 25):
# read at the start, the last knot's state was left free, and every classical and hyperbolic plan
# of a walk lifted both feet 1 cm at the last knot with 50 N still on a point (measured). At the
# end, every knot after the initial (measured) one is constrained, the last included.
# (NormalCondition.reads_interval_end; STATE_AT_INTERVAL_END below, by name)

# How DCC (14) is imposed on an interval of the discretized problem (settings.contact.dcc_discretization).
# "rate" bounds zeta = d/dt(h n^T f) at the interval's start, under the interval's
# control, as (14) reads. Under forward Euler the product at the next knot is
# phi_k+1 = phi_k + dt zeta + dt^2 h' (n^T f)', and the cross term is not bounded: in a walk's turn a
# converged plan had a point 0.5 mm up with 0 N at one knot, 50.6 mm up with 9.9 N at the next
# (phi = 0.50 N m) and down again at the one after, with both intervals' rows at their bound
# (measured). Two forms close it:
# "difference" bounds the product's finite difference between the interval's two knots,
# (phi_k+1 - phi_k) / dt <= -K_bs phi_k + eps (:func:`dcc_difference`), read from both knots' state
# variables: phi_k+1 <= (1 - K_bs dt) phi_k + dt eps, so with K_bs dt >= 1, h n^T f <= dt eps at every
# knot after the first. With the authors' K_bs dt = 2 it reads phi_k + phi_k+1 <= dt eps, the
# classical relaxation (9) over two knots, no longer a bound on a rate. The same bound written on the
# Euler step of the start state (equal at a feasible point) was a worse NLP: TALOS stood for 10 s.
# "both_ends" imposes (14) at the interval's end too, at x_k+1 under the interval's control: still a
# bound on rates. Neither walked every scenario (docs/design.md, "DCC between knots").
# "invariant" (the default) is "rate" with h n^T f <= eps / K_bs at every knot, DCC's invariant set
# (ocp; "rate" and "both_ends" ask it at the horizon's last knot only): the hop above is then out of
# bounds, and at the knots' ends of each interval the product is at most eps / K_bs.
DCC_DISCRETIZATIONS: tuple[str, ...] = ("rate", "difference", "both_ends", "invariant")


@dataclass(frozen=True)
class ComplementarityParameters:
    """The variants' parameters (units in settings.ContactSettings)."""

    dcc_gain: float = 20.0          # K_bs, eq. (14)
    dcc_epsilon: float = 0.05       # eps, eq. (14)
    hyperbolic_scaling: float = 500.0  # k_h, eq. (20)
    hyperbolic_gain: float = 250.0  # K_fz, eq. (22)
    classical_epsilon: float = 0.004  # eps, eq. (9)
    max_force_rate: float = 100.0   # M_f, eqs. (21)-(22), (51)
    planar_scaling: float = 10.0    # k_t, eq. (31)
    planar_epsilon: float = 0.005   # eps_p, eq. (102)

    @classmethod
    def from_settings(cls, contact, max_force_rate: float | None = None) -> "ComplementarityParameters":
        """From settings.ContactSettings (the toy problem passes its own force-rate bound)."""
        return cls(contact.dcc_gain, contact.dcc_epsilon, contact.hyperbolic_scaling,
                   contact.hyperbolic_gain, contact.classical_epsilon,
                   contact.max_force_rate if max_force_rate is None else max_force_rate,
                   contact.planar_scaling, contact.planar_epsilon)


def sech(z):
    """sech(z) = 1 / cosh(z), without overflow (cosh is clamped where sech < 1e-26)."""
    return 1.0 / ca.cosh(ca.fmin(ca.fabs(z), 60.0))


def complementarity_product(h, f_n):
    """phi = h(p) n(p)^T f, the product that complementarity drives to zero (eq. 8)."""
    return h * f_n


def contact_product(terrain: Terrain, p, f):
    """phi = h(p) n(p)^T f of one contact point (eq. 8)."""
    return complementarity_product(terrain.height(p), ca.dot(terrain.normal(p), f))


def dcc_difference(prm: ComplementarityParameters, phi, phi_next, dt: float):
    """DCC (14) over one interval of a discretized problem, as (g, lower, upper):
    (phi_k+1 - phi_k) / dt <= -K_bs phi_k + eps (see :data:`DCC_DISCRETIZATIONS`)."""
    return (phi_next - phi) / dt + prm.dcc_gain * phi, -ca.inf, prm.dcc_epsilon


def dcc_difference_residual(prm: ComplementarityParameters, phi, phi_next, dt: float) -> np.ndarray:
    """How far each point violates :func:`dcc_difference` (0 where it holds), numerically."""
    g, _, ub = dcc_difference(prm, np.asarray(phi, float), np.asarray(phi_next, float), dt)
    return np.maximum(np.asarray(g, float).ravel() - ub, 0.0)


def interval_normal_rows(kind: str, discretization: str, prm: ComplementarityParameters, dt: float,
                         start: tuple, end: tuple) -> list[tuple[str, object]]:
    """A contact point's normal condition over one interval as the whole-body problem imposes it
    (STATE_AT_INTERVAL_END, DCC_DISCRETIZATIONS): rows r <= 0, as (term name, r).

    `start` and `end` are (h, n^T f, h', (n^T f)') at the interval's start and end, the rates under
    the interval's control (normal_rates). Written once for both readers: CasADi expressions give the
    NLP's rows (ocp), numbers give a plan's residuals (:func:`interval_normal_residual`)."""
    if kind == "dcc" and discretization == "difference":                   # (14), between knots
        g, _, ub = dcc_difference(prm, complementarity_product(*start[:2]), complementarity_product(*end[:2]), dt)
        return [("normal", g - ub)]
    g, _, ub = normal_complementarity(kind, prm, *(end if STATE_AT_INTERVAL_END[kind] else start))
    rows = [("normal", g - ub)]                                            # (9), (14), (21)
    if kind == "dcc" and discretization == "both_ends":      # (14) at the interval's end too
        g, _, ub = normal_complementarity("dcc", prm, *end)
        rows.append(("normal_interval_end", g - ub))
    return rows


def has_invariant_row(kind: str, discretization: str) -> bool:
    """Whether the variant bounds DCC's invariant set h n^T f <= eps / K_bs at an interval's end
    (:func:`invariant_row`): DCC on its rate, at every knot ("invariant") or at the last."""
    return kind == "dcc" and discretization != "difference"


def invariant_weight(discretization: str, last):
    """Where DCC's invariant row (:func:`invariant_row`) holds: 1 at every interval with the
    "invariant" discretisation, else `last` (1 at the horizon's last interval, 0 elsewhere)."""
    return 1.0 if discretization == "invariant" else last


def invariant_row(prm: ComplementarityParameters, configured: ComplementarityParameters, end: tuple, at):
    """DCC's invariant set at an interval's end, h n^T f <= eps / K_bs (14), as a row r <= 0 where `at`
    is 1, and the constant -1 where it is 0 (a knot the variant leaves to the rates); eps is `prm`'s
    (relaxed by a continuation), K_bs the `configured` one's."""
    phi = complementarity_product(*end[:2])
    return at * (phi - prm.dcc_epsilon / configured.dcc_gain) - (1 - at)


def interval_normal_residual(kind: str, discretization: str, prm: ComplementarityParameters, dt: float,
                             start: tuple, end: tuple, last: bool = False) -> np.ndarray:
    """How far each point violates its normal condition over one interval (0 where it holds),
    numerically: the rows of :func:`interval_normal_rows`, and the invariant row where the variant has
    one (at every knot with "invariant", else at the `last` interval's end). Each entry of `start` and
    `end` may be an array over the points."""
    start, end = (tuple(ca.DM(np.asarray(v, float).ravel()) for v in t) for t in (start, end))
    rows = [r for _, r in interval_normal_rows(kind, discretization, prm, dt, start, end)]
    if has_invariant_row(kind, discretization):
        rows.append(invariant_row(prm, prm, end, invariant_weight(discretization, 1.0 if last else 0.0)))
    return np.max([np.maximum(np.asarray(ca.DM(r), float).ravel(), 0.0) for r in rows], axis=0)


class NormalCondition:
    """One normal complementarity variant of a contact point: its constraint (g, lower, upper),
    which knot of an interval it reads (STATE_AT_INTERVAL_END above), and its numeric residual.

    ``h`` is the point's height h(p), ``f_n`` the normal force n^T f, ``h_dot``
    and ``f_n_dot`` their time derivatives along the dynamics. On flat ground
    ``h_dot = p_z'`` and ``f_n_dot = u_f,z``; in general they come from the
    chain rule of eq. (12) (see :func:`normal_rates`).
    """

    name = ""
    reads_interval_end = False

    def constraint(self, prm: ComplementarityParameters, h, f_n, h_dot, f_n_dot):
        raise NotImplementedError

    def residual(self, prm: ComplementarityParameters, h, f_n, h_dot, f_n_dot) -> np.ndarray:
        """How far each point violates the inequality (0 where it holds), numerically."""
        g, _, ub = self.constraint(prm, ca.DM(h), ca.DM(f_n), ca.DM(h_dot), ca.DM(f_n_dot))
        return np.maximum(np.asarray(ca.DM(g)).ravel() - ub, 0.0)


class DynamicComplementarity(NormalCondition):
    """DCC, eq. (14): zeta <= -K_bs phi + eps, with zeta = d/dt(h n^T f) of eq. (12)."""

    name = "dcc"

    def constraint(self, prm, h, f_n, h_dot, f_n_dot):
        zeta = h_dot * f_n + h * f_n_dot
        g = zeta + prm.dcc_gain * complementarity_product(h, f_n)
        return g, -ca.inf, prm.dcc_epsilon


class HyperbolicComplementarity(NormalCondition):
    """Eqs. (21)-(22) as corrected (the report's errata):
    -M_f <= f_n' <= -K_fz (1 - delta) f_n + delta M_f,  delta = sech(k_h h)   (eq. 20)."""

    name = "hyperbolic"
    reads_interval_end = True

    def constraint(self, prm, h, f_n, h_dot, f_n_dot):
        delta = sech(prm.hyperbolic_scaling * h)
        g = f_n_dot + prm.hyperbolic_gain * (1 - delta) * f_n - delta * prm.max_force_rate
        return g, -ca.inf, 0.0


class ClassicalComplementarity(NormalCondition):
    """Eq. (9): the relaxed complementarity h n^T f <= eps."""

    name = "classical"
    reads_interval_end = True

    def constraint(self, prm, h, f_n, h_dot, f_n_dot):
        return complementarity_product(h, f_n), -ca.inf, prm.classical_epsilon


NORMAL_CONDITIONS: dict[str, NormalCondition] = {c.name: c for c in (
    DynamicComplementarity(), HyperbolicComplementarity(), ClassicalComplementarity())}
STATE_AT_INTERVAL_END: dict[str, bool] = {name: c.reads_interval_end for name, c in NORMAL_CONDITIONS.items()}


def _variant(variants: dict, kind: str, what: str):
    """A variant by name, or a ValueError naming the known ones."""
    if kind not in variants:
        raise ValueError(f"unknown {what} complementarity '{kind}' (expected one of {', '.join(variants)})")
    return variants[kind]


def normal_condition(kind: str) -> NormalCondition:
    """The normal variant by name (settings.contact.normal)."""
    return _variant(NORMAL_CONDITIONS, kind, "normal")


def normal_complementarity(kind: str, prm: ComplementarityParameters, h, f_n, h_dot, f_n_dot):
    """The normal complementarity constraint of one contact point, as (g, lower, upper)."""
    return normal_condition(kind).constraint(prm, h, f_n, h_dot, f_n_dot)


def normal_rates(terrain: Terrain, p, f, p_dot, f_dot):
    """(h, n^T f, d/dt h, d/dt n^T f) of a point by the chain rule of eqs. (11)-(12)."""
    ps, fs, ps_dot, fs_dot = (ca.SX.sym(name, 3) for name in ("p", "f", "p_dot", "f_dot"))
    h = terrain.height(ps)
    f_n = ca.dot(terrain.normal(ps), fs)
    z, z_dot = ca.vertcat(ps, fs), ca.vertcat(ps_dot, fs_dot)
    rates = ca.Function("normal_rates", [ps, fs, ps_dot, fs_dot],
                        [h, f_n, ca.jtimes(h, z, z_dot), ca.jtimes(f_n, z, z_dot)])
    return tuple(rates(p, f, p_dot, f_dot))   # p, f may be expressions (kinematic contact points)


class PlanarCondition:
    """One planar complementarity variant of a contact point: the point's velocity p' from its
    control u_p (eqs. 23, 30-31), and the rows it adds to the interval (None: none)."""

    name = ""

    def velocity(self, prm: ComplementarityParameters, h, u_p):
        raise NotImplementedError

    def constraint(self, prm: ComplementarityParameters, p_dot, f):
        return None


class TanhPlanar(PlanarCondition):
    """T(p) = R_plane diag(tanh(k_t h), tanh(k_t h), 1): a point slides only when it is off the
    ground (the planar DCC of section 3.1, flat ground, R_plane = I)."""

    name = "tanh"

    def velocity(self, prm, h, u_p):
        scale = ca.tanh(prm.planar_scaling * h)
        return ca.vertcat(scale * u_p[0], scale * u_p[1], u_p[2])


class RelaxedPlanar(PlanarCondition):
    """p' = u_p, with eq. (102): -eps_p <= diag(t^T p') t^T f <= eps_p."""

    name = "relaxed"

    def velocity(self, prm, h, u_p):
        return u_p

    def constraint(self, prm, p_dot, f):
        g = ca.vertcat(p_dot[0] * f[0], p_dot[1] * f[1])
        return g, -prm.planar_epsilon * ca.DM.ones(2), prm.planar_epsilon * ca.DM.ones(2)


PLANAR_CONDITIONS: dict[str, PlanarCondition] = {c.name: c for c in (TanhPlanar(), RelaxedPlanar())}


def planar_condition(kind: str) -> PlanarCondition:
    """The planar variant by name (settings.contact.planar)."""
    return _variant(PLANAR_CONDITIONS, kind, "planar")


def planar_velocity(kind: str, prm: ComplementarityParameters, h, u_p):
    """Contact-point velocity p' from its control u_p (eqs. 23, 30-31), by variant."""
    return planar_condition(kind).velocity(prm, h, u_p)


# How sharply the planar condition of a rigid foot (:func:`foot_planar_dcc`) picks its lowest points
# [1/m]: a point 1 cm above the lowest weighs e^-10 of it, so a foot standing on an edge or a corner
# is gated by that edge or corner, and a flat foot by all four points alike.
LOWEST_POINT_SHARPNESS = 1000.0


def lowest_point_weights(heights):
    """Weights (n,) that pick a foot's lowest points, smoothly: softmax(-k h), shifted by the mean
    height so that no exponential overflows; equal when the foot is flat."""
    n = heights.numel()
    e = ca.exp(-LOWEST_POINT_SHARPNESS * (heights - ca.sum1(heights) / n))
    return e / ca.sum1(e)


def foot_planar_dcc(prm: ComplementarityParameters, heights, point_velocities, yaw_rate, radius: float, u_foot,
                    foot_load=None, slide=0.0, load_scale=1.0, heights_end=None,
                    gate_at_lower_end=False):
    """The planar DCC (29)-(31) of one rigid foot, once per foot: (g, lower, upper), g = 0 (3 rows).

    Per point, (30)-(31) read p_i,xy' = tanh(k_t h_i) u_p,xy: a point on the ground does not slide.
    The points of a rigid foot move together, so once they are on the ground their 8 planar rows
    hold 3 degrees of freedom (a rank-deficient Jacobian). Here the foot's planar twist at its lowest
    points -- the weighted velocity v_low = sum w_i p_i,xy' (:func:`lowest_point_weights`) and its yaw
    rate, scaled by `radius` to a velocity -- is tanh(k_t h_low) u_foot, h_low = sum w_i h_i. Flat
    on the ground (all h_i = 0) that is every point at rest in the plane, as (30)-(31) ask; on an
    edge it is both points of the edge at rest (the foot may roll about it); on one corner it also
    stops the foot yawing about that corner, which (30)-(31) would allow.

    ``slide`` > 0 relaxes the gate the more, the less the foot carries: tanh(k_t h_low) + slide
    exp(-F_z / load_scale), with F_z the foot's normal load (`foot_load`) [N]. A foot on the ground
    may then slide in proportion to how unloaded it is. It is the mode search's continuation
    (planning/mode_search.py): on the ground the gate's derivative in h is 0 while the foot does not move,
    so an unloaded foot has no gradient towards lifting, and a loaded one none towards unloading;
    relaxed, the costs that would move the foot reach its load and its height, and with ``slide``
    back at 0 it must lift to keep moving. At 0 the rows are (29)-(31).

    With ``heights_end`` (the points' heights at the interval's end; settings.contact.planar_gate)
    the lowest points are those lowest on average over the interval, whose velocities are the
    points' displacement between its two knots: w = softmax(-k (h_k + h_k+1) / 2). Read at the
    start only, a foot flat at 0.5 mm that pitches onto its toes in one interval has its centroid
    held while its toes, on the ground at the end, slide 6 mm carrying 7 N (measured). With
    ``gate_at_lower_end`` the gate reads the lower of those points' heights at the two knots too,
    so that a foot 2 cm up at the start that lands within the interval may not slide while its load
    grows (docs/design.md, "The planar gate over the interval"). At h_k+1 = h_k the rows are those
    read at the start.
    """
    w = lowest_point_weights(heights if heights_end is None else (heights + heights_end) / 2)
    h_low = ca.dot(w, heights)
    if heights_end is not None and gate_at_lower_end:
        ends = ca.vertcat(h_low, ca.dot(w, heights_end))
        h_low = ca.dot(lowest_point_weights(ends), ends)
    gate = ca.tanh(prm.planar_scaling * h_low)
    if foot_load is not None:
        gate = gate + slide * ca.exp(-ca.fmax(foot_load, 0) / load_scale)
    twist = ca.vertcat(point_velocities[0:2, :] @ w, radius * yaw_rate)
    return twist - gate * u_foot, ca.DM.zeros(3), ca.DM.zeros(3)


def planar_complementarity(kind: str, prm: ComplementarityParameters, p_dot, f):
    """The rows a planar variant adds: eq. (102) for the relaxed one; nothing for tanh."""
    return planar_condition(kind).constraint(prm, p_dot, f)


def normal_residual(kind: str, prm: ComplementarityParameters, h, f_n, h_dot, f_n_dot) -> np.ndarray:
    """How far each point violates its normal complementarity inequality (0 where it holds), numerically."""
    return normal_condition(kind).residual(prm, h, f_n, h_dot, f_n_dot)
