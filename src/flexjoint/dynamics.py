"""Link-side rigid-body dynamics of an arm through the C core: ``mass_matrix(arm, q)``, ``bias(arm, q, v)`` (C(q, v) v
+ g(q)), ``forward(arm, q, v, tau)``, ``potential(arm, q)`` (docs/serial.md). ``prepared(arm)`` gives the arm in C
form once for many calls."""

from .core.dynamics import bias, forward, mass_matrix, potential, prepared, terms

__all__ = ["bias", "forward", "mass_matrix", "potential", "prepared", "terms"]
