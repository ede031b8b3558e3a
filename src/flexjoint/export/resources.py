"""The FMU's resources file, ``resources/flexjoint.bin``: the scenario's model, its tables and the variables map in
the format csrc/fmi/fj_fmu.h defines and reads back (header with sizes, version, token and a checksum, so that a
corrupt or mismatched resources folder is an FMI error with a message, not a crash)."""

from __future__ import annotations

import struct
from typing import List

from ..core.image import ModelImage
from .variables import Var

MAGIC = b"FJFMURES"
FORMAT = 1          # FJF_FORMAT
HEADER_BYTES = 256  # FJF_HEADER_BYTES
VAR_BYTES = 128     # FJF_VAR_BYTES
NAME_BYTES = 96     # FJF_NAME_BYTES
FILE_NAME = "flexjoint.bin"  # FJF_RESOURCE_FILE


def fnv1a(data: bytes) -> int:
    """64-bit FNV-1a, the checksum fj_fmu.c computes."""
    h = 1469598103934665603
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def pack(img: ModelImage, variables: List[Var], token: str) -> bytes:
    """The resources file's bytes."""
    tok = token.encode()
    ver = img.version.encode()
    if len(tok) >= 64 or len(ver) >= 32:  # pragma: no cover - both are made here
        raise ValueError("token or version too long for the resources header")
    body = bytearray()

    def section(data: bytes) -> int:
        off = HEADER_BYTES + len(body)
        body.extend(data)
        body.extend(b"\0" * (-len(body) % 8))
        return off

    o_model = section(img.model)
    o_tab = section(img.tables)
    o_rel = section(b"".join(struct.pack("<QQ", a, b) for a, b in img.relocations))
    recs = []
    for v in variables:
        name = v.name.encode()
        if len(name) >= NAME_BYTES:
            raise ValueError(f"variable name {v.name!r} is longer than {NAME_BYTES - 1} bytes")
        recs.append(struct.pack("<IIQdQ", v.vr, v.kind, v.where, v.start, v.also) + name.ljust(NAME_BYTES, b"\0"))
    o_var = section(b"".join(recs))
    o_x0 = section(struct.pack(f"<{len(img.x0)}d", *img.x0))
    head = bytearray(HEADER_BYTES)
    head[0:8] = MAGIC
    struct.pack_into("<II", head, 8, FORMAT, HEADER_BYTES)
    struct.pack_into("<Q", head, 16, HEADER_BYTES + len(body))
    head[32:64] = ver.ljust(32, b"\0")
    head[64:128] = tok.ljust(64, b"\0")
    struct.pack_into("<QQIId", head, 128, img.sizeof_model, img.sizeof_data, img.nrec, img.n, img.T_s)
    struct.pack_into("<10Q", head, 160, o_model, len(img.model), o_tab, len(img.tables), o_rel, len(img.relocations),
                     o_var, len(variables), o_x0, len(img.x0))
    data = bytes(head) + bytes(body)
    struct.pack_into("<Q", head, 24, fnv1a(data[32:]))
    return bytes(head) + bytes(body)

