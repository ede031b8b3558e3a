"""Export a scenario for other tools: :func:`export_fmu` writes a Co-Simulation FMU (FMI 3.0 or 2.0) whose binary is
the C core with the scenario inside (docs/fmi.md). This layer may import ``core`` and ``config``."""

from .fmu import export_fmu

__all__ = ["export_fmu"]
