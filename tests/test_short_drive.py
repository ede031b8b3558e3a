"""The drive kind `short` (zero voltage), added through the drive table alone: one entry in csrc/engine/fj_drives.c
and one config class. A spinning rotor with shorted terminals brakes: its kinetic energy goes into copper and
friction losses, and the currents follow the back-EMF through R and L."""

from __future__ import annotations

import numpy as np

import flexjoint as fj


def test_short_is_in_the_table_and_brakes_a_spinning_motor():
    sc = fj.paper_scenario("a", "pd", duration=0.2).with_updates(
        controllers=[{"type": "short"}, {"type": "short"}],
        plant={"arm": {"g": 0.0}},
        initial={"theta_dot": [20.0, -10.0], "q_dot": [20.0, -10.0]},
    )
    ds = fj.simulate(sc).dataset
    assert np.all(ds.u_d.values == 0.0) and np.all(ds.u_q.values == 0.0)
    assert np.all(ds.switch.values == 0)
    assert np.all(ds.energy_in.values == 0.0)  # nothing delivered at zero voltage
    w0 = np.abs(ds.theta_dot.isel(time=0).values)
    w1 = np.abs(ds.final_theta_dot.values)
    assert np.all(w1 < 0.9 * w0), (w0, w1)
    assert np.all(ds.energy_loss.values > 1.0)
    # on average the motor torque gamma k_t i_q opposes the motor's motion (braking power > 0)
    assert np.all((ds.i_q * ds.theta_dot).mean("time").values < 0)
    assert np.isnan(ds.switching_rate.values).all() and np.isnan(ds.sliding_lost_fraction.values).all()
