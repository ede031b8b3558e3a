"""Loader for the C core (``libflexjoint``), through cffi in ABI mode.

The declarations are read from the very headers the core was compiled with (installed next to it, in
``include/``: every public header of the C layers, the internal ``*_impl.h`` ones are not installed), ``fj.h`` first,
then every other one in name order (a drive kind's parameter header among them), each following its
``#include "..."`` lines, so there is one definition of every struct. The headers keep to what a small preprocessor here understands (include guards, ``#include``,
integer ``#define`` constants and ``#ifdef``/``#ifndef``/``#else``/``#endif``, evaluated with no macro defined but
the include guards: the double-precision build). At import the struct sizes seen by cffi are checked against
``fj_sizeof`` in the library, so a layout mismatch fails loudly instead of corrupting memory. cffi releases the
GIL around every C call, which is what lets :func:`flexjoint.simulate_many` run scenarios in parallel threads.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import cffi

#: the package folder: the core and its headers are installed there
_HERE = Path(__file__).resolve().parent.parent

#: the header the declarations start from
TOP_HEADER = "fj.h"
_LIB_NAMES = ["libflexjoint.so", "libflexjoint.dylib", "flexjoint.dll"]

# what to do when the compiled core is missing: a source tree (src/flexjoint, next to csrc/) needs `make dev`
_HOWTO_BUILD = ("this is a source tree: run `make dev` in the repository to build the core into it"
                if (_HERE.parent.parent / "csrc").is_dir() else
                "reinstall the package (pip install .) so that its C core is built")


def _core_dirs() -> List[Path]:
    """Folders that may hold the compiled core and its ``include/``: the package folder, then every ``flexjoint``
    folder on sys.path (an editable install keeps the Python sources in the source tree and the compiled files in
    site-packages)."""
    dirs = [_HERE]
    spec = importlib.util.find_spec("flexjoint")
    for loc in (spec.submodule_search_locations or []) if spec else []:
        dirs.append(Path(loc))
    for entry in sys.path:
        try:
            dirs.append(Path(entry) / "flexjoint")
        except TypeError:  # pragma: no cover - non-path entries
            continue
    seen, out = set(), []
    for d in dirs:
        r = d.resolve() if d.exists() else d
        if r not in seen:
            seen.add(r)
            out.append(r)
    return out


def _find_core() -> Tuple[Path, Path]:
    """The library and the include folder next to it (the first folder of :func:`_core_dirs` that has both)."""
    for d in _core_dirs():
        for name in _LIB_NAMES:
            if (d / name).is_file() and (d / "include" / TOP_HEADER).is_file():
                return d / name, d / "include"
    looked = ", ".join(str(d) for d in _core_dirs()[:3])
    raise ImportError(f"flexjoint: compiled core ({_LIB_NAMES[0]} with include/{TOP_HEADER}) not found "
                      f"(looked in {looked}, ...); {_HOWTO_BUILD}")


_DIRECTIVE = re.compile(r"^\s*#\s*(\w+)\s*(.*?)\s*$")


def preprocess(include_dir: Path, top: str = TOP_HEADER, defined: Optional[set] = None,
               rest: bool = False) -> Tuple[str, Dict[str, int]]:
    """The C declarations of ``top`` and the headers it includes (each once, in include order), then (``rest``)
    those of every other header of ``include_dir`` in name order, with comments and
    preprocessor lines removed and integer ``#define`` constants substituted; returns (text, constants). Handles
    what the public headers use: include guards, ``#include "x.h"`` (``<...>`` is skipped), ``#define NAME
    integer``, ``#ifdef``/``#ifndef``/``#else``/``#endif``; anything else is an error, so a header cannot silently
    drift out of what cffi is given."""
    defined = set(defined or ())
    consts: Dict[str, int] = {}
    seen: set = set()
    out: List[str] = []

    def read(name: str) -> None:
        if name in seen:
            return
        seen.add(name)
        path = include_dir / name
        if not path.is_file():
            raise ImportError(f"flexjoint: C header {name} not found in {include_dir}; {_HOWTO_BUILD}")
        text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), path.read_text(), flags=re.S)
        stack: List[bool] = []  # is each open conditional's current branch active
        for ln_no, line in enumerate(text.splitlines(), 1):
            m = _DIRECTIVE.match(line)
            active = all(stack)
            if not m:
                if active:
                    out.append(line)
                continue
            kw, arg = m.group(1), m.group(2)
            if kw in ("ifdef", "ifndef"):
                stack.append((arg in defined) == (kw == "ifdef"))
            elif kw == "else":
                stack[-1] = not stack[-1]
            elif kw == "endif":
                stack.pop()
            elif not active:
                continue
            elif kw == "include":
                inc = re.match(r'"([^"]+)"', arg)
                if inc:
                    read(inc.group(1))
            elif kw == "define":
                dm = re.match(r"(\w+)\s*(\S*)$", arg)
                if not dm:
                    raise ImportError(f"flexjoint: {name}:{ln_no}: unsupported #define {arg!r}")
                defined.add(dm.group(1))
                if dm.group(2):
                    if not re.fullmatch(r"-?\d+", dm.group(2)):
                        raise ImportError(f"flexjoint: {name}:{ln_no}: #define {dm.group(1)} is not an integer")
                    consts[dm.group(1)] = int(dm.group(2))
            else:
                raise ImportError(f"flexjoint: {name}:{ln_no}: unsupported preprocessor line #{kw}")
        if stack:
            raise ImportError(f"flexjoint: {name}: unterminated #if")

    read(top)
    if rest:
        for other in sorted(p.name for p in include_dir.glob("*.h")):
            read(other)
    body = "\n".join(out)
    for cname in sorted(consts, key=len, reverse=True):
        body = re.sub(rf"\b{cname}\b", str(consts[cname]), body)
    return body, consts


LIBRARY_PATH, INCLUDE_DIR = _find_core()
ffi = cffi.FFI()
_cdef, DEFINES = preprocess(INCLUDE_DIR, rest=True)
ffi.cdef(_cdef)
lib = ffi.dlopen(str(LIBRARY_PATH))

MAX_JOINTS = DEFINES["FJ_MAX_JOINTS"]
NREC = DEFINES["FJ_NREC"]

#: the structs fj_sizeof reports, by its index
SIZED = ["fj_model", "fj_data", "fjc_meas", "fjc_out", "fj_drive", "fj_ref", "fj_plant", "fj_sensing", "fj_inverter",
         "fj_cmd", "fj_batch"]
for _i, _name in enumerate(SIZED):
    _c = lib.fj_sizeof(_i)
    _p = ffi.sizeof(_name)
    if _c != _p:  # pragma: no cover - a build defect
        raise ImportError(f"flexjoint: ABI mismatch for {_name}: C says {_c} bytes, cffi says {_p}")

#: the core's version must be the package's: a core built from other sources (a stale `make dev`) is refused
_core_version = ffi.string(lib.fj_version()).decode()
from .._version import __version__ as _pkg_version  # noqa: E402

if _core_version != _pkg_version:  # pragma: no cover - a build defect
    raise ImportError(f"flexjoint: the C core at {LIBRARY_PATH} is version {_core_version}, the package is "
                      f"{_pkg_version}; {_HOWTO_BUILD}")

__all__ = ["ffi", "lib", "DEFINES", "MAX_JOINTS", "NREC", "INCLUDE_DIR", "LIBRARY_PATH", "preprocess"]
if sys.version_info < (3, 11):  # pragma: no cover
    raise ImportError("flexjoint needs Python >= 3.11")
