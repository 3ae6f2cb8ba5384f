"""Converged first plans shipped with the package, so that the first plan after start is a warm solve.

The cold start (cold_start.ColdStart's continuation from the unloaded-foot guess) takes 600-1000 Ipopt
iterations, 25-50 s on a 2-core machine, while the robot gets nothing. From standing, the first
plan depends on the goal only through its direction: the cold start keeps the feet's heading, and
beyond ``targets.settle_distance`` the references (57)-(62) are the same for every distance. So a
few converged plans from standing, one per direction, cover every far goal of a robot that stands
where it started. An entry holds the standing state it was solved from, the references, and the
converged primal and dual point.

An entry is used only for the problem it was solved for: it carries the problem's
:func:`problem_fingerprint`, a hash of the NLP's constraint and cost values at fixed points and of
its bounds, which any change of the robot model, of the formulation, of a weight or of a bound
changes. A changed config finds no entry and falls back to the cold start. The plans are
translation-invariant on flat ground, so an entry also serves a robot standing elsewhere with the
same heading; the first cycle warm-starts from it after the state is matched (the entry's first
knot replaced by the estimate).

``dcc-planner plans --robot NAME`` builds the entries (``config/plans/``); a test checks that the
shipped ones match the shipped configs.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..model.contact_state import load_threshold
from .mirror import Mirror
from ..problem.layout import REFERENCE, TRACKED_REFERENCES, References
from ..problem.ocp import DCCProblem
from ..solvers.solution import Solution
from .planner_state import standing_state
from ..model.robot_model import GRAVITY
from ..settings import CONFIG_DIR

PLANS_DIR = CONFIG_DIR / "plans"
"""Where the shipped plans are (package data beside the params files)."""

# the directions of the shipped plans, counter-clockwise from the robot's heading [rad]
DIRECTIONS = {"ahead": 0.0, "ahead-left": math.pi / 4, "left": math.pi / 2, "back-left": 3 * math.pi / 4,
              "back": math.pi, "back-right": -3 * math.pi / 4, "right": -math.pi / 2,
              "ahead-right": -math.pi / 4}


def mirrored_direction(name: str) -> str:
    """The direction's mirror image in the sagittal plane: right for left, ahead-right for ahead-left."""
    return name.replace("left", "#").replace("right", "left").replace("#", "right")


GOAL_DISTANCES = (1.0, 0.5, 2.0)
"""How far each shipped plan's goal is [m], in the order tried: beyond the settle and slow-down
distances, so that the references are the same up to rounding, to which the cold start is
sensitive (from standing, TALOS's cold start towards 1 m ahead fails where 0.5 m converges)."""

STATE_TOLERANCE = 0.05
"""Largest difference of the estimate from an entry's state (m, rad, and forces in units of m|g|)."""
REFERENCE_TOLERANCE = 0.4
"""Largest difference of the references' vectors (the direction's cosine and sine, the CoM
velocity, the centroid target relative to the centroid): the nearest of 8 directions is within it."""


def problem_fingerprint(problem: DCCProblem) -> str:
    """A hash of what the NLP computes: each interval's constraints and cost at fixed points near the
    standing state, the bounds of the states, controls and constraints, and the horizon."""
    rng = np.random.default_rng(18)
    chi = standing_state(problem)
    ref = References(centroid_target=np.array([0.1, 0.02]), foot_yaw=0.05, com_velocity=np.array([0.1, 0.01, 0.0]),
                     travel_yaw=0.1, frame_rotation=np.eye(3), settle=0.3).vector()
    values = [np.array([problem.N, problem.dt, problem.nx, problem.nu, problem.n_g_block], dtype=float)]
    for k in range(problem.N):
        x = chi + 1e-2 * rng.standard_normal(problem.nx)
        x1 = chi + 1e-2 * rng.standard_normal(problem.nx)
        u = 1e-1 * rng.standard_normal(problem.nu)
        g, cost = problem.interval(x, u, x1, ref, problem.knot_weights[k])
        values += [np.asarray(g).ravel(), np.asarray(cost).ravel()]
    values += [problem.x_lb, problem.x_ub, problem.u_lb, problem.u_ub, problem.g_block_lb, problem.g_block_ub]
    v = np.concatenate(values)
    v = np.where(np.isfinite(v), v, np.sign(v) * 1e300)
    v = np.where(np.abs(v) < 1e-9, 0.0, v) + 0.0          # no sign or noise of zeros
    text = ",".join(np.format_float_scientific(x, precision=6) for x in v)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class Entry:
    """One converged first plan from standing."""

    name: str
    fingerprint: str
    chi: np.ndarray          # the state it was solved from
    references: np.ndarray   # References.vector() of its solve
    centroid: np.ndarray     # (x, y) of the mean contact point at chi
    w: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    iterations: int          # what its solve took: the cold start's, or the re-solve's from an earlier entry
    solve_time_s: float

    def save(self, path: Path) -> None:
        np.savez_compressed(path, name=self.name, fingerprint=self.fingerprint, chi=self.chi,
                            references=self.references, centroid=self.centroid, w=self.w, lam_g=self.lam_g,
                            lam_x=self.lam_x, iterations=self.iterations, solve_time_s=self.solve_time_s)

    @classmethod
    def load(cls, path: Path) -> "Entry":
        with np.load(path) as d:
            return cls(name=str(d["name"]), fingerprint=str(d["fingerprint"]), chi=d["chi"],
                       references=d["references"], centroid=d["centroid"], w=d["w"], lam_g=d["lam_g"],
                       lam_x=d["lam_x"], iterations=int(d["iterations"]), solve_time_s=float(d["solve_time_s"]))


def _relative_references(vector: np.ndarray, centroid: np.ndarray) -> np.ndarray:
    """The tracked references (layout.TRACKED_REFERENCES, the centroid target first) with the centroid
    target relative to the centroid."""
    v = np.array(REFERENCE.pick(vector, TRACKED_REFERENCES), dtype=float)
    v[:2] -= centroid
    return v


class PlanLibrary:
    """The entries of one folder that belong to one problem."""

    def __init__(self, problem: DCCProblem, folder: Path | str = PLANS_DIR):
        self.problem = problem
        self.folder = Path(folder)
        self.fingerprint = problem_fingerprint(problem)
        self._mirror: Mirror | None = None       # lateral_image's reflection, built at first use
        self._symmetric = True                   # False once Mirror has found the robot not symmetric
        self.entries = []
        for path in sorted(self.folder.glob("*.npz")) if self.folder.is_dir() else []:
            entry = Entry.load(path)
            if entry.fingerprint == self.fingerprint and entry.w.shape == (problem.n_w,):
                self.entries.append(entry)

    def _move(self, chi: np.ndarray, d: np.ndarray) -> None:
        """Move a state (in place) by d (x, y) on the ground: its positions; nothing else changes."""
        P = self.problem
        for name in ["com", "p_B"] + ([] if P.kinematic_points else ["p"]):
            value = P.X.get_np(chi, name).copy()
            value[:2] = value[:2] + (d[:, None] if value.ndim == 2 else d)
            P.X.set_np(chi, name, value)

    def _translated(self, entry: Entry, d: np.ndarray) -> np.ndarray:
        """The entry's plan moved by d (x, y) on the ground, knot by knot."""
        P = self.problem
        step = P.nx + P.nu
        w = entry.w.copy()
        for k in range(P.N + 1):
            self._move(w[k * step:k * step + P.nx], d)     # a view: moved in w
        return w

    def state_distance(self, entry: Entry, chi: np.ndarray, centroid: np.ndarray) -> float:
        """The largest difference of chi from the entry's state moved under it, forces in units of m|g|."""
        P = self.problem
        ref = entry.chi.copy()
        self._move(ref, centroid - entry.centroid)
        diff = np.abs(chi - ref)
        scale = np.ones(P.nx)
        scale[P.X.slices["f"]] = 1.0 / (P.robot.mass * np.linalg.norm(GRAVITY))
        return float(np.max(diff * scale))

    def nearest_direction(self, refs: References, centroid: np.ndarray) -> tuple[Entry, Solution] | None:
        """The entry whose direction of travel (its centroid target's, relative to its centroid) is
        nearest to the references', whatever the state, as a guess moved under the centroid (the mode
        search's seed: a converged step of the same problem), or None without one."""
        if not self.entries:
            return None
        want = np.asarray(refs.centroid_target[:2]) - centroid
        def heading(e: Entry) -> np.ndarray:
            return REFERENCE.get_np(e.references, "centroid_target") - e.centroid

        best = max(self.entries, key=lambda e: float(np.dot(want, heading(e)) / (np.linalg.norm(heading(e)) + 1e-12)))
        return best, self._guess(best, centroid)

    def lateral_image(self, entry: Entry, centroid: np.ndarray) -> tuple[Entry, Solution] | None:
        """The mode search's second seed: the entry's mirror image across the heading, the same step
        with the other foot first, as a guess moved under the centroid. That is the entry of the
        mirrored direction (right for left) where there is one whose other foot steps first, a
        converged plan with its multipliers (the shipped `right` plan is solved from the reflected
        `left` one, ``dcc-planner plans --mirror``); else, and for a direction that is its own image
        (ahead, back), the entry reflected (core.mirror), its multipliers zero (they are not
        reflected); None for a robot that is not symmetric.

        Measured from a side walk's stall (docs/design.md, "The last step"): from the `right` entry
        the trailing foot stepped in (115 iterations); from the `left` entry reflected, the same
        plan (120 iterations)."""
        name = mirrored_direction(entry.name)
        image = next((e for e in self.entries if e.name == name), None) if name != entry.name else None
        if image is not None and self.first_unloaded(image) == self.first_unloaded(entry):
            image = None      # a cold start's plan of that direction, not solved from the mirror image
        if image is None:
            if self._mirror is None and self._symmetric:
                try:
                    self._mirror = Mirror(self.problem)
                except ValueError:
                    self._symmetric = False
            if self._mirror is None:
                return None
            w = self._mirror.plan(entry.w)
            image = replace(entry, name=f"{entry.name} mirrored", w=w,
                            centroid=self.problem.points(w[:self.problem.nx])[:2].mean(axis=1),
                            lam_g=np.zeros_like(entry.lam_g), lam_x=np.zeros_like(entry.lam_x))
        return image, self._guess(image, centroid)

    def first_unloaded(self, entry: Entry) -> str | None:
        """The foot whose load first falls under contact_state's threshold along the entry's plan (the
        foot that steps first), or None if neither does."""
        P = self.problem
        fz = P.unpack(entry.w).state("f")[:, 2, :]
        threshold = load_threshold(P.robot.mass)
        first = {foot: np.flatnonzero(fz[:, idx].sum(axis=1) < threshold) for foot, idx in P.feet_index.items()}
        return min(((k[0], foot) for foot, k in first.items() if k.size), default=(None, None))[1]

    def _guess(self, entry: Entry, centroid: np.ndarray) -> Solution:
        w = self._translated(entry, centroid - entry.centroid)
        return Solution.unsolved(self.problem.unpack(w), entry.lam_g.copy(), entry.lam_x.copy(), f"library {entry.name}")

    def match(self, chi: np.ndarray, refs: References, centroid: np.ndarray) -> tuple[Entry, Solution] | None:
        """The nearest entry for a solve from chi with refs, as a guess moved under the robot, or None."""
        best, best_d = None, math.inf
        rel = _relative_references(refs.vector(), centroid)
        for entry in self.entries:
            if self.state_distance(entry, chi, centroid) > STATE_TOLERANCE:
                continue
            d = float(np.max(np.abs(rel - _relative_references(entry.references, entry.centroid))))
            if d <= REFERENCE_TOLERANCE and d < best_d:
                best, best_d = entry, d
        if best is None:
            return None
        return best, self._guess(best, centroid)
