"""What the C core's drive table says about each drive kind (its output, whether it tracks tau_d, whether it has
sliding surfaces, its parameters' C type, its float twin), for the layers above the simulation layer, which do not
see the core."""

from __future__ import annotations

from ..core.enums import DRIVE_KINDS, DriveKind, drive_pwm
from ..errors import ConfigError

__all__ = ["DriveKind", "drive_kind", "drive_kinds", "drive_pwm"]


def drive_kinds() -> dict:
    """Every kind of the drive table: name -> :class:`DriveKind`."""
    return dict(DRIVE_KINDS)


def drive_kind(name: str) -> DriveKind:
    """The drive table's entry of drive kind ``name`` (a controller's ``type``)."""
    try:
        return DRIVE_KINDS[name]
    except KeyError:
        raise ConfigError(f"controller type {name!r}: unknown; allowed: {', '.join(map(repr, DRIVE_KINDS))}") from None
