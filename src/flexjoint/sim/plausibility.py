"""The net under every run: checks of a finished run's result that a drive engineer would make before believing
it, each a sentence when it fails (docs/metrics.md, "Plausibility"). A run that fails one still returns its result
(the physics may be right and the scenario the problem), but never silently: :func:`flexjoint.simulate` and
:meth:`flexjoint.Simulator.result` warn with :class:`PlausibilityWarning`, the dataset's ``plausibility`` attribute
lists the findings one per line (``"ok"`` when there are none; a finding of one joint starts with "joint N:"), the
metrics table puts them into its ``message`` column and ``flexjoint run`` prints them.

- **Energy balance**: the plant is passive, so the stored energy (kinetic, spring, gravity, magnetic) can grow only
  by what the inverter delivered less what was dissipated: ΔE_stored = E_in − E_loss, which the integrator keeps to
  its truncation error (about 1e-8 of the energy moved at T_s = 1 µs, docs/model.md). A mismatch above
  :data:`ENERGY_TOLERANCE` of the energy moved means the step is too coarse for the plant (or the plant gained
  energy it was not given). Not checked where the links of the external arm move (another model drives them and
  its work on the joints is not counted here).
- **Back-EMF above the bus**: where |λ0 ω_e| exceeds the largest voltage the inverter can apply, (4/3) U0, the
  current is no longer controllable; a real bridge would conduct through its diodes, which the model does not
  represent, so currents and torques there are not a drive's.
- **Current above the rating**: a joint whose inverter has a rated peak current (``i_peak``, docs/task.md §4) and
  whose phase current passed it: how far, in how many samples, and what the protection did (a
  :class:`RatingWarning`).
- **Non-finite metrics**: a per-joint metric that is NaN or Inf where the run defines it (a steady window that was
  empty, a switching rate of a drive that does not switch and the like are not findings).
"""

from __future__ import annotations

import math
import warnings
from typing import List

import numpy as np

from .result import rating_notes

__all__ = ["PlausibilityWarning", "RatingWarning", "ENERGY_TOLERANCE", "findings", "check"]

#: the largest energy-balance mismatch accepted, relative to the energy moved in the run (|E_in| + |E_loss| + the
#: stored energy at the start and the end), and an absolute floor [J] for runs that move almost nothing
ENERGY_TOLERANCE = 1e-3
ENERGY_FLOOR = 1e-9

#: per-joint metrics that are NaN by definition in some runs (an empty steady window, a drive that does not switch
#: or has no sliding surfaces, a run of no samples) or infinite (the band of a drive without sliding surfaces): not
#: findings
_MAY_BE_NAN = {"rms_error_steady_full", "max_error_steady_full", "switching_rate", "sliding_lost_fraction",
               "dq_clipped_fraction", "inverter_loss", "inverter_loss_switching", "band_d", "band_q",
               # the over-current record: NaN without a rating or a trip (docs/task.md §4)
               "rated_peak_current", "peak_i_phase", "fault_time", "fault_current",
               # the thermal results: NaN on a joint without a network, time_to_T_max NaN while T_w stays below T_max,
               # the margin infinite while the winding does not warm (docs/thermal.md §5)
               "peak_T_w", "T_max", "thermal_margin", "time_to_T_max", "final_T_w", "final_T_h",
               "copper_loss_energy"}


class PlausibilityWarning(UserWarning):
    """A finished run failed a plausibility check (:mod:`flexjoint.sim.plausibility`)."""


class RatingWarning(PlausibilityWarning):
    """A run whose phase currents passed an inverter's rated peak (docs/task.md §4); the result has the details
    (``fault``, ``fault_time``, ``over_rating_samples`` per joint)."""


def _links_driven_from_outside(scenario) -> bool:
    """The external arm (the link side of another model) with moving links: the links then do work on the joints
    that the run does not count (the host's model has it), so the plant is not passive and the balance does not
    apply. Blocked links (no initial link rate, no held acceleration) do no work. Likewise an ideal torque source
    (drive 'ideal'), whose motor side is set every sample (docs/task.md §5)."""
    arm = scenario.plant.arm
    if scenario.controllers is not None and any(c.type == "ideal" for c in scenario.controllers):
        return True  # an ideal torque source's motor side is set from outside the plant every sample (task.md §5)
    if getattr(arm, "kind", None) != "external":
        return False
    n = scenario.plant.n
    q_dot0 = scenario.initial.vector(n)[n: 2 * n]
    return any(v != 0.0 for v in arm.accelerations()) or any(v != 0.0 for v in q_dot0)


def _energy_finding(result) -> List[str]:
    from ..core.plant import CPlant

    scenario, get = result.scenario, result.per_joint
    if _links_driven_from_outside(scenario):
        return []
    n = scenario.plant.n
    names = ("q", "q_dot", "theta", "theta_dot", "i_d", "i_q")
    x_end = np.concatenate([get(f"final_{v}") for v in names])
    cp = CPlant(scenario.plant)
    e0 = sum(cp.energy(scenario.initial.vector(n)).values())
    e1 = sum(cp.energy(x_end).values())
    e_in = float(get("energy_in").sum())
    e_loss = float(get("energy_loss").sum())
    mismatch = (e1 - e0) - (e_in - e_loss)
    scale = abs(e_in) + abs(e_loss) + abs(e0) + abs(e1)
    if not math.isfinite(mismatch):
        return [f"the energy balance is not finite (stored {e0:g} -> {e1:g} J, delivered {e_in:g} J, dissipated "
                f"{e_loss:g} J)"]
    if abs(mismatch) <= ENERGY_TOLERANCE * scale + ENERGY_FLOOR:
        return []
    what = "gained" if mismatch > 0 else "lost"
    return [f"the passive plant {what} {abs(mismatch):.4g} J more than the inverter delivered less the losses "
            f"({abs(mismatch) / scale:.3g} of the {scale:.4g} J moved; stored {e0:.6g} -> {e1:.6g} J, delivered "
            f"{e_in:.6g} J, dissipated {e_loss:.6g} J): the integration step is too coarse for this plant; lower "
            "settings.sample_time or raise settings.n_sub"]


def findings(result) -> List[str]:
    """The plausibility findings of a result, one sentence each (empty: the run passed every check). Reads the
    per-joint variables only (a result whose dataset is not built yet stays so)."""
    sc, get = result.scenario, result.per_joint
    out: List[str] = []
    out += _energy_finding(result)
    emf_over, u_max, peak_emf = get("emf_over_fraction"), get("u_max"), get("peak_abs_emf")
    for j in range(sc.plant.n):
        frac = float(emf_over[j])
        if frac > 0:
            out.append(f"joint {j + 1}: the back-EMF exceeded the largest voltage the inverter can apply, (4/3) U0 = "
                       f"{float(u_max[j]):.4g} V, in {100 * frac:.3g} % of the samples (peak "
                       f"{float(peak_emf[j]):.4g} V): the current is not controllable there (a real "
                       "bridge would conduct through its diodes, which the model does not represent)")
    out += rating_notes(result)
    for name in result.per_joint_names():
        if name in _MAY_BE_NAN:
            continue
        bad = [int(j) + 1 for j in np.nonzero(~np.isfinite(np.asarray(get(name), dtype=float)))[0]]
        if bad:
            out.append(f"the metric {name} is not finite on joint(s) {', '.join(map(str, bad))}")
    return out


def check(result, stacklevel: int = 3):
    """Run the checks on ``result``: record them in its dataset's ``plausibility`` attribute and warn once per
    finding (a current above its rating with a :class:`RatingWarning`)."""
    found = findings(result)
    result.set_plausibility("\n".join(found) if found else "ok")
    rating = set(rating_notes(result))
    for f in found:
        warnings.warn(f"scenario {result.scenario.name!r}: {f}", RatingWarning if f in rating else PlausibilityWarning,
                      stacklevel=stacklevel)
    return result
