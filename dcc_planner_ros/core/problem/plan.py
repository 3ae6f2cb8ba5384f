"""A plan of the horizon: the states chi_0..chi_N and the controls U_0..U_{N-1} (76), by name.

The decision vector ``w = [chi_0, U_0, chi_1, U_1, ..., chi_{N-1}, U_{N-1}, chi_N]`` is unpacked into a
:class:`Plan` once; readers then ask for a block of every knot by its name in the problem's layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import Layout


def shifted_plan(X: np.ndarray, U: np.ndarray, knots: int) -> tuple[np.ndarray, np.ndarray]:
    """A plan's states (N+1, nx) and controls (N, nu) from knot `knots` on, the last ones held."""
    return (np.concatenate([X[knots:], np.repeat(X[-1:], knots, axis=0)]),
            np.concatenate([U[knots:], np.repeat(U[-1:], knots, axis=0)]))


@dataclass(frozen=True)
class Plan:
    """States X (N+1, nx) at the knots and controls U (N, nu) on the intervals, laid out by
    `states` and `controls` (the problem's chi and U layouts)."""

    X: np.ndarray
    U: np.ndarray
    states: Layout
    controls: Layout

    @classmethod
    def from_vector(cls, w: np.ndarray, states: Layout, controls: Layout) -> "Plan":
        """The plan of a decision vector w."""
        w = np.asarray(w).ravel()
        nx, step = states.size, states.size + controls.size
        N = (len(w) - nx) // step
        X = np.array([w[k * step:k * step + nx] for k in range(N + 1)])
        U = np.array([w[k * step + nx:(k + 1) * step] for k in range(N)])
        return cls(X, U, states, controls)

    @property
    def knots(self) -> int:
        """N, the intervals of the horizon."""
        return len(self.U)

    def vector(self) -> np.ndarray:
        """The decision vector w of the plan."""
        parts = []
        for k in range(self.knots):
            parts += [self.X[k], self.U[k]]
        parts.append(self.X[self.knots])
        return np.concatenate(parts)

    def state(self, name: str) -> np.ndarray:
        """A state block at every knot, (N+1, rows[, cols])."""
        return self.states.get_np(self.X, name)

    def control(self, name: str) -> np.ndarray:
        """A control block on every interval, (N, rows[, cols])."""
        return self.controls.get_np(self.U, name)

    def shifted(self, knots: int) -> "Plan":
        """The plan from knot `knots` on, its last knot and control held over the knots past its end."""
        return Plan(*shifted_plan(self.X, self.U, knots), self.states, self.controls)
