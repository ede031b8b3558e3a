"""Loader for the C core (``libflexjoint``), through cffi in ABI mode.

The declarations are read from the very header the core is compiled with (``include/fj.h``), so there is one
definition of every struct. At import the struct sizes seen by cffi are checked against ``fj_sizeof`` in the
library, so a layout mismatch fails loudly instead of corrupting memory. cffi releases the GIL around every C
call, which is what lets :func:`flexjoint.simulate_many` run scenarios in parallel threads.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import cffi

_HERE = Path(__file__).resolve().parent.parent  # the package folder: the core and its headers are installed there


#: the public headers, in dependency order (fj.h includes fj_sensor.h)
HEADERS = ["fj_sensor.h", "fj.h"]


# what to do when the compiled core is missing: a source tree (src/flexjoint, next to csrc/) needs `make dev`
_HOWTO_BUILD = ("this is a source tree: run `make dev` in the repository to build the core into it"
                if (_HERE.parent.parent / "csrc").is_dir() else
                "reinstall the package (pip install .) so that its C core is built")


def _header_text() -> str:
    texts = []
    for name in HEADERS:
        path = _HERE / "include" / name
        if not path.exists():
            raise ImportError(f"flexjoint: C header not found at {path}; {_HOWTO_BUILD}")
        texts.append(path.read_text())
    text = "\n".join(texts)
    defines = dict(re.findall(r"^#define\s+(FJ_[A-Z0-9_]+)\s+(\d+)\s*$", text, flags=re.M))
    lines = [ln for ln in text.splitlines() if not ln.lstrip().startswith("#")]
    body = "\n".join(lines)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    for name, value in defines.items():
        body = re.sub(rf"\b{name}\b", value, body)
    return body, {k: int(v) for k, v in defines.items()}


def _library_path() -> Path:
    names = ["libflexjoint.so", "libflexjoint.dylib", "flexjoint.dll"]
    for name in names:
        p = _HERE / name
        if p.exists():
            return p
    raise ImportError(f"flexjoint: compiled core not found in {_HERE} (looked for {', '.join(names)}); {_HOWTO_BUILD}")


ffi = cffi.FFI()
_cdef, DEFINES = _header_text()
ffi.cdef(_cdef)
lib = ffi.dlopen(str(_library_path()))

MAX_JOINTS = DEFINES["FJ_MAX_JOINTS"]
NREC = DEFINES["FJ_NREC"]

for _i, _name in enumerate(["fj_model", "fj_data", "fj_meas", "fj_switch", "fj_ctrl_slot", "fj_ref"]):
    _c = lib.fj_sizeof(_i)
    _p = ffi.sizeof(_name)
    if _c != _p:  # pragma: no cover - a build defect
        raise ImportError(f"flexjoint: ABI mismatch for {_name}: C says {_c} bytes, cffi says {_p}")

__all__ = ["ffi", "lib", "DEFINES", "MAX_JOINTS", "NREC"]
if sys.version_info < (3, 11):  # pragma: no cover
    raise ImportError("flexjoint needs Python >= 3.11")
