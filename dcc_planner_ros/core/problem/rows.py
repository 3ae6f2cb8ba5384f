"""The rows of one interval's constraint block, by name.

The block stacks the interval's rows in groups, in this order (ocp.DCCProblem):

====================  =====================================================  =====================
group                 terms                                                  reads
====================  =====================================================  =====================
defect                dynamics (37)-(43)                                     x_k, u_k, x_{k+1}
knot_equalities       contact_points (44), com (45), unit_quaternion (47)    x_{k+1}
interval_equalities   centroidal_momentum (46), planar_dcc (29)-(31)         x_k, u_k (x_{k+1})
knot_inequalities     friction_cone (49), feet_distance (53),                x_{k+1}
                      feet_height_difference (54), com_height (55),
                      angular_momentum (56), point_heights (52)
complementarity       normal (9), (14), (21), normal_interval_end (14),      x_k, u_k, x_{k+1}
                      planar_relaxed (102), dcc_invariant (14)
====================  =====================================================  =====================

A term's rows need not be contiguous (a contact point's normal and planar rows alternate, point after
point); a group's are. Each term carries its bounds, so the block's bounds, the row slices, the rows
the Gauss-Newton Hessian keeps (the cheap ones) and the rows of the next knot (the stage form's) are
all derived from the names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GROUPS = ("defect", "knot_equalities", "interval_equalities", "knot_inequalities", "complementarity")
"""The groups of rows, in the block's order."""

KNOT_GROUPS = ("knot_equalities", "knot_inequalities")
"""The groups of rows of the interval's end knot x_{k+1} alone (the stage form puts them in stage k+1)."""


@dataclass
class RowTerm:
    """A named set of rows of the block, with its equation's number in the report."""

    name: str
    group: str
    equation: str
    rows: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)


def bound_violation(g: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float:
    """The largest violation of lb <= g <= ub (0 where it holds)."""
    return float(max(np.max(lb - g, initial=0), np.max(g - ub, initial=0)))


class ConstraintRows:
    """The block's rows as named terms, added in the block's order."""

    def __init__(self):
        self.size = 0
        self.terms: dict[str, RowTerm] = {}
        self._groups: list[str] = []

    def add(self, group: str, name: str, size: int, lower=0.0, upper=0.0, equation: str = "") -> None:
        """`size` rows of term `name` next, bounded by lower <= g <= upper (scalars or one per row)."""
        if group not in GROUPS:
            raise ValueError(f"unknown row group '{group}' (expected one of {', '.join(GROUPS)})")
        if self._groups and group != self._groups[-1]:
            if group in self._groups or GROUPS.index(group) < GROUPS.index(self._groups[-1]):
                raise ValueError(f"the rows of group '{group}' come after those of '{self._groups[-1]}'")
        if not self._groups or group != self._groups[-1]:
            self._groups.append(group)
        term = self.terms.setdefault(name, RowTerm(name, group, equation))
        if term.group != group:
            raise ValueError(f"the term '{name}' is in group '{term.group}', not '{group}'")
        term.rows += range(self.size, self.size + size)
        term.lower += list(np.broadcast_to(np.asarray(lower, float), (size,)))
        term.upper += list(np.broadcast_to(np.asarray(upper, float), (size,)))
        self.size += size

    def of(self, *names: str) -> np.ndarray:
        """The rows of the terms `names` (those the problem has), in the block's order."""
        return np.array(sorted(r for n in names if n in self.terms for r in self.terms[n].rows), dtype=int)

    def term_rows(self, name: str, within: str | None = None) -> np.ndarray:
        """A term's rows, counted in the block or from the start of its group `within`."""
        rows = self.of(name)
        return rows - self.group(within).start if within else rows

    def group(self, group: str) -> slice:
        """The rows of a group (contiguous)."""
        rows = self.of(*(t.name for t in self.terms.values() if t.group == group))
        if not rows.size:
            return slice(self.size, self.size)
        return slice(int(rows[0]), int(rows[-1]) + 1)

    @property
    def groups(self) -> dict[str, slice]:
        """Each group's rows, in the block's order."""
        return {g: self.group(g) for g in self._groups}

    def stage_split(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(the defect's rows, the rows of the end knot x_{k+1} alone, the rest: the rows of the
        interval (x_k, u_k)), the split of the stage form (solvers.stage_rti, solvers.fatrop_nlp)."""
        def of(groups):
            return np.array([r for g in self._groups if g in groups
                             for r in range(self.group(g).start, self.group(g).stop)], dtype=int)
        return of(("defect",)), of(KNOT_GROUPS), of(tuple(g for g in GROUPS if g not in KNOT_GROUPS + ("defect",)))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of every row of the block."""
        lb, ub = np.empty(self.size), np.empty(self.size)
        for term in self.terms.values():
            lb[term.rows], ub[term.rows] = term.lower, term.upper
        return lb, ub

    def names(self, group: str | None = None) -> list[str]:
        """The terms' names (of one group), in the order they were first added."""
        return [t.name for t in self.terms.values() if group is None or t.group == group]
