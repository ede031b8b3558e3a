"""Reading a TOML file with errors a user can act on (one reader for scenarios, sweep specs and joint-parameter
files): a missing file, a folder, text that is not UTF-8, an unreadable file and invalid TOML each become one
:class:`~flexjoint.errors.ConfigError` naming the file and what it should be."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Tuple

from ..errors import ConfigError


def read_toml(path: str | os.PathLike, what: str) -> Tuple[dict, str]:
    """The parsed TOML of the file ``path`` and its text; ``what`` names the file in messages (``"scenario file"``,
    ``"sweep spec"``, ...)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {p}") from None
    except IsADirectoryError:
        raise ConfigError(f"{what} {p}: is a folder; give the {what}'s TOML file") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{what} {p}: not a UTF-8 text file ({e.reason} at byte {e.start}); a {what} is TOML "
                          "text") from None
    except OSError as e:
        raise ConfigError(f"cannot read {what} {p}: {e.strerror or e}") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{what} {p}: not valid TOML: {e}") from None
