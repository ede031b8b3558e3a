"""Link-side rigid-body dynamics of an arm through the C core: ``mass_matrix(arm, q)``, ``bias(arm, q, v)`` (C(q, v) v
+ g(q)), ``forward(arm, q, v, tau)``, ``inverse(arm, q, v, a)`` (M a + C v + g, the RNEA), ``gravity(arm, q)``,
``potential(arm, q)`` (docs/serial.md). ``prepared(arm)`` gives the arm in C
form once for many calls."""

from .core.dynamics import bias, forward, gravity, inverse, mass_matrix, potential, prepared, terms

__all__ = ["bias", "forward", "gravity", "inverse", "mass_matrix", "potential", "prepared", "terms"]
