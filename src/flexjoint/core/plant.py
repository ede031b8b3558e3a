"""The plant alone, evaluated by the C core: its state derivative ``dx/dt = f(x, u)`` (``fj_deriv``, docs/model.md
§2-4) and the quantities ``fj_plant_init`` derives from it. Plain numpy arrays in and out; the cffi objects stay
here. :mod:`flexjoint.sim.operating` builds the static equilibrium and the plant Jacobian on top of this.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..config.plant import Plant
from ._core import ffi
from ._core import lib
from .build import _c_plant

__all__ = ["CPlant"]


def _ptr(a: np.ndarray):
    return ffi.cast("double *", ffi.from_buffer(a))


class CPlant:
    """A plant in C form, validated and derived once (``fj_plant_init``), for many evaluations of its equations.

    ``n``: joints; ``k_t`` [N m/A] and ``u_max`` [V]: per joint, as the core derives them ((3/2) P lambda0 and
    (4/3) U0); :meth:`deriv`: the state derivative of the 6 n physical states; :meth:`energy`: the stored energies."""

    def __init__(self, plant: Plant):
        self._cp = _c_plant(plant)
        self.plant = plant
        self.n = plant.n
        self.k_t = np.array([self._cp.k_t[j] for j in range(self.n)])
        self.u_max = np.array([self._cp.u_max[j] for j in range(self.n)])

    @property
    def c(self):
        """The C ``fj_plant *`` (for the core's functions that take a plant)."""
        return self._cp

    def energy(self, x: Sequence[float]) -> dict:
        """The stored energies of the conservative part at the 6 n physical states ``x`` (``fj_energy``): ``kinetic``
        (links and motors), ``spring``, ``gravity`` (potential), ``magnetic`` [J]."""
        xx = np.zeros(8 * self.n)
        xx[: 6 * self.n] = np.asarray(x, float)
        e = ffi.new("double[4]")
        lib.fj_energy(self._cp, _ptr(xx), e + 0, e + 1, e + 2, e + 3)
        return dict(kinetic=e[0], spring=e[1], gravity=e[2], magnetic=e[3])

    def deriv(self, x: Sequence[float], u_d: Sequence[float], u_q: Sequence[float]) -> np.ndarray:
        """dx/dt of the 6 n physical states (q, q_dot, theta, theta_dot, i_d, i_q; docs/model.md §1) at ``x``
        with the dq voltages ``u_d``, ``u_q`` [V] held (``fj_deriv``; the two energy states are left out)."""
        n = self.n
        xx = np.zeros(8 * n)
        xx[: 6 * n] = np.asarray(x, float)
        ud = np.ascontiguousarray(u_d, dtype=float)
        uq = np.ascontiguousarray(u_q, dtype=float)
        dx = np.zeros(8 * n)
        lib.fj_deriv(self._cp, _ptr(xx), _ptr(ud), _ptr(uq), _ptr(dx))
        return dx[: 6 * n]
