"""Inverter and voltage transformation of model.md §5 (fj_park, fj_avg_inverter in csrc/plant/fj_plant.c).

    u_d =  (2/3) sum_k u_k cos theta_k,   u_q = -(2/3) sum_k u_k sin theta_k,
    theta_1 = theta_e, theta_2 = theta_e - 2 pi/3, theta_3 = theta_e + 2 pi/3,   u_k = s_k U0, s_k in {-1, +1}.

* fj_park equals the formula written out (independent oracle) and ignores a common (zero-sequence) offset.
* The six active switching vectors have |u_dq| = (4/3) U0 at any theta_e, 60 degrees apart in the stationary
  frame; the two zero vectors (all +U0, all -U0) give 0.
* fj_avg_inverter clips (u_d, u_q) to the hexagon spanned by the active vectors (circumradius (4/3) U0,
  inradius (4/3) U0 cos 30 deg): a command inside is returned unchanged, one outside lands on the boundary with
  its direction kept. The hexagon's radius in direction phi (stationary frame, vertices at j pi/3) is
  r(phi) = (4/3) U0 cos(pi/6) / cos((phi mod pi/3) - pi/6) (edge normals at pi/6 + j pi/3).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from conftest import oracle_park
from flexjoint.core._core import ffi, lib

U0 = 120.0
rng = np.random.default_rng(2019)
THETAS = np.concatenate([[0.0, math.pi / 6, math.pi / 3, -2.0, 100.0], rng.uniform(-50, 50, 200)])


def park(theta_e, u1, u2, u3):
    ud, uq = ffi.new("double *"), ffi.new("double *")
    lib.fj_park(theta_e, u1, u2, u3, ud, uq)
    return ud[0], uq[0]


def avg(theta_e, U0, u_d, u_q):
    ud, uq = ffi.new("double *", u_d), ffi.new("double *", u_q)
    clipped = lib.fj_avg_inverter(theta_e, U0, ud, uq)
    return clipped, ud[0], uq[0]


def dq_to_ab(theta_e, u_d, u_q):
    c, s = math.cos(theta_e), math.sin(theta_e)
    return c * u_d - s * u_q, s * u_d + c * u_q


def hexagon_radius(phi, U0):
    return (4 / 3) * U0 * math.cos(math.pi / 6) / math.cos((phi % (math.pi / 3)) - math.pi / 6)


def test_park_matches_the_formula():
    for th in THETAS:
        u = rng.uniform(-200, 200, 3)
        np.testing.assert_allclose(park(th, *u), oracle_park(th, *u), rtol=1e-12, atol=1e-10)


def test_zero_sequence_voltage_has_no_effect():
    for th in THETAS:
        u = rng.uniform(-200, 200, 3)
        c0 = rng.uniform(-500, 500)
        a = park(th, *u)
        b = park(th, *(u + c0))
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * 500)
        # and a non-common change does have an effect
        assert np.hypot(*np.subtract(park(th, u[0] + 1.0, u[1], u[2]), a)) > 0.5


def test_active_vectors_have_magnitude_four_thirds_U0_and_zero_vectors_none():
    for th in THETAS:
        angles = []
        for s in itertools.product((-1, 1), repeat=3):
            ud, uq = park(th, *(U0 * np.array(s)))
            if len(set(s)) == 1:
                assert math.hypot(ud, uq) < 1e-12 * U0
                continue
            assert abs(math.hypot(ud, uq) - 4 / 3 * U0) < 1e-12 * U0
            ua, ub = dq_to_ab(th, ud, uq)
            angles.append(math.atan2(ub, ua))
        # in the stationary frame the six vectors sit at j pi / 3, whatever theta_e
        k = np.sort(np.mod(np.round(np.array(angles) / (math.pi / 3)), 6))
        np.testing.assert_array_equal(k, np.arange(6))
        np.testing.assert_allclose(np.array(angles) / (math.pi / 3), np.round(np.array(angles) / (math.pi / 3)),
                                   atol=1e-12)


def test_averaged_inverter_leaves_commands_inside_the_hexagon():
    inr = 4 / 3 * U0 * math.cos(math.pi / 6)
    for th in THETAS:
        for _ in range(5):
            r = rng.uniform(0, 0.999) * inr
            a = rng.uniform(-math.pi, math.pi)
            ud, uq = r * math.cos(a), r * math.sin(a)
            clipped, ud2, uq2 = avg(th, U0, ud, uq)
            assert clipped == 0 and ud2 == ud and uq2 == uq
        # between inradius and circumradius: inside iff r < r(phi) of the hexagon
        phi = rng.uniform(-math.pi, math.pi)
        rh = hexagon_radius(phi, U0)
        c, s = math.cos(phi - th), math.sin(phi - th)  # dq direction whose stationary angle is phi
        clipped, ud2, uq2 = avg(th, U0, 0.999 * rh * c, 0.999 * rh * s)
        assert clipped == 0 and abs(math.hypot(ud2, uq2) - 0.999 * rh) < 1e-9


@pytest.mark.parametrize("U0_", [120.0, 600.0])
def test_averaged_inverter_clips_onto_the_boundary_keeping_direction(U0_):
    for th in THETAS:
        phi = rng.uniform(-math.pi, math.pi)
        rh = hexagon_radius(phi, U0_)
        r = rh * rng.uniform(1.001, 5.0)
        ud, uq = r * math.cos(phi - th), r * math.sin(phi - th)
        clipped, ud2, uq2 = avg(th, U0_, ud, uq)
        assert clipped == 1
        assert abs(math.hypot(ud2, uq2) - rh) < 1e-9 * rh          # on the boundary
        assert abs(ud * uq2 - uq * ud2) < 1e-9 * r * rh             # parallel ...
        assert ud * ud2 + uq * uq2 > 0                              # ... and same direction
    # a command along an active vector (stationary angle j pi/3) is clipped to that vertex, |u| = (4/3) U0
    for j in range(6):
        th = rng.uniform(-10, 10)
        phi = j * math.pi / 3
        clipped, ud2, uq2 = avg(th, U0_, 1e3 * math.cos(phi - th), 1e3 * math.sin(phi - th))
        assert clipped == 1 and abs(math.hypot(ud2, uq2) - 4 / 3 * U0_) < 1e-9 * U0_
