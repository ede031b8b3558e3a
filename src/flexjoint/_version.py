"""The version of flexjoint: this line is its only definition (the build reads it into the package metadata)."""

__version__ = "0.1.0"
