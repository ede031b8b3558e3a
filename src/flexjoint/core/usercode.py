"""User controllers in C (docs/your-controller.md): compiled at run time, cached by content, loaded as drives.

A controller file (the interface of ``csrc/ctrl/fjc_user.h``, installed with the library in ``include/ctrl/``) is
compiled by the machine's C compiler (``$CC``, else ``cc``, ``gcc`` or ``clang``) with the core's flags (``-std=c99
-O3 -fno-math-errno``, no ``-ffast-math``) into a shared object, together with a generated wrapper in the same
translation unit: the wrapper exports the table of ``fj_drive_user.h`` (``fj_user_entry``), converts the engine's
double values to the controller's precision and back, and lets the compiler inline the controller's step into it.

Steps on a cache miss, in a temporary folder of the cache:

1. the file alone, ``-fsyntax-only``: a syntax error, or a missing or mistyped init/reset/step (checked by its
   ``FJC_USER_CONTROLLER`` line), fails here with the compiler's words at the file's own lines (``#line``);
2. the file preprocessed: its ``<name>_params`` struct, whose fields (fjc_real scalars and arrays) are the
   parameters a scenario must set; parsed by cffi, their offsets checked again by the compiler in step 3;
3. the wrapper and the file compiled into one object (static or global variables in it are refused: every joint
   and every run of the process share the object's code and data), linked against the core (the library's
   functions, ``fjc_switching_law`` etc.) into ``ctrl.so``;
4. ``meta.json`` written, the folder renamed to its key: the entry appears whole or not at all.

The cache folder is ``$FLEXJOINT_CACHE_DIR``, else ``$XDG_CACHE_HOME/flexjoint``, else ``~/.cache/flexjoint``
(``controllers/<key>/``), never inside the package. The key is a SHA-256 of the file's text, the precision, the
flags, the compiler's identity (path and ``--version``), the interface headers, the wrapper and the core's version,
so an edited file, another compiler or another flexjoint version compiles anew. Several threads or processes
compiling the same controller at once each build in their own temporary folder; the first rename wins and the
others use its entry. A process loads each entry once (``dlopen``) and keeps it loaded.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

import cffi
import numpy as np

from .._atomic import clean_stale
from ..config.controllers import user_declaration
from ..errors import ControllerError
from ._core import DEFINES, INCLUDE_DIR, LIBRARY_PATH, ffi, lib

#: the controller library the file is compiled against (headers, sources) and the runner files of the MCU tool
CTRL_DIR = INCLUDE_DIR / "ctrl"
EMBEDDED_DIR = INCLUDE_DIR / "embedded"
#: the core's flags (CMakeLists.txt: -O3 -fno-math-errno, C99, Release), position-independent for a shared object
FLAGS = ["-std=c99", "-O3", "-DNDEBUG", "-fno-math-errno", "-fPIC", "-Wall", "-Wextra"]
#: what must be an error for the checks of FJC_USER_CONTROLLER and of the wrapper to hold, per compiler family
ERRORS = {"gcc": ["-Werror=incompatible-pointer-types", "-Werror=implicit-function-declaration",
                  "-Werror=int-conversion", "-Werror=return-type"],
          "clang": ["-Werror=incompatible-pointer-types", "-Werror=incompatible-function-pointer-types",
                    "-Werror=implicit-function-declaration", "-Werror=int-conversion", "-Werror=return-type"]}
#: the float build, as for the library's own float build (CMakeLists.txt: FJ_F32_WARN): no implicit double
F32 = ["-DFJC_SINGLE_PRECISION", "-Werror=double-promotion", "-Werror=float-conversion"]
#: the wrapper's version: part of the cache key
WRAPPER_VERSION = 1
ENTRY_SYMBOL = "fj_user_entry_v1"

# the entry function of a compiled controller, called through a small FFI of its own (the core's headers do not
# declare it: the core does not define it)
_uffi = cffi.FFI()
_uffi.cdef(f"const void *{ENTRY_SYMBOL}(void);")


# ---------------------------------------------------------------------------------------------- the compiler
@dataclass(frozen=True)
class Compiler:
    path: str      #: the executable
    version: str   #: the first line of its ``--version``
    family: str    #: "gcc" or "clang"


_compilers: Dict[str, Compiler] = {}
_lock = threading.Lock()


def find_compiler() -> Compiler:
    """The machine's C compiler: ``$CC`` if set, else the first of ``cc``, ``gcc``, ``clang`` on PATH. Raises
    ControllerError when there is none."""
    env = os.environ.get("CC", "").strip()
    with _lock:
        if env in _compilers:
            return _compilers[env]
    names = [env] if env else ["cc", "gcc", "clang"]
    for name in names:
        path = shutil.which(name)
        if path is None:
            continue
        try:
            out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError):
            continue
        first = (out.stdout or out.stderr).strip().splitlines()
        version = first[0] if first else "unknown"
        family = "clang" if "clang" in (out.stdout + out.stderr).lower() else "gcc"
        comp = Compiler(path, version, family)
        with _lock:
            _compilers[env] = comp
        return comp
    if env:
        raise ControllerError(f"$CC = {env!r}: no such compiler on PATH; a C controller is compiled at run time: set "
                              "CC to a C compiler (gcc or clang), or unset it to use cc")
    raise ControllerError("no C compiler found (looked for cc, gcc and clang on PATH, and $CC is not set): a C "
                          "controller is compiled at run time with the machine's C compiler; install one (Debian, "
                          "Ubuntu: apt-get install gcc; macOS: xcode-select --install) or set CC")


# ---------------------------------------------------------------------------------------------- the cache
def package_dir() -> Path:
    """The installed package's folder (the cache is never inside it)."""
    return Path(__file__).resolve().parents[1]


def cache_dir() -> Path:
    """Where compiled controllers are kept: ``$FLEXJOINT_CACHE_DIR``, else ``$XDG_CACHE_HOME/flexjoint``, else
    ``~/.cache/flexjoint``, then ``controllers/``. Raises ControllerError for a folder inside the package."""
    env = os.environ.get("FLEXJOINT_CACHE_DIR")
    if env:
        base = Path(env).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "flexjoint"
    d = (base / "controllers").resolve()
    pkg = package_dir()
    if d == pkg or pkg in d.parents:
        raise ControllerError(f"the controller cache {d} is inside the package ({pkg}); flexjoint never writes "
                              "there: set FLEXJOINT_CACHE_DIR to a folder outside it")
    return d


def _headers_hash() -> str:
    h = hashlib.sha256()
    for p in sorted(CTRL_DIR.glob("*.h")) + [INCLUDE_DIR / "fj_drive_user.h", INCLUDE_DIR / "fj_base.h"]:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def flags(precision: str, comp: Compiler) -> List[str]:
    """The compiler flags of a controller build of ``precision`` ("double" or "float")."""
    return FLAGS + ERRORS[comp.family] + (F32 if precision == "float" else [])


def cache_key(code: str, precision: str, comp: Compiler) -> str:
    """The content hash that names a build (see the module docstring)."""
    blob = json.dumps(dict(code=code, precision=precision, flags=flags(precision, comp), compiler=[comp.path,
                           comp.version], headers=_headers_hash(), wrapper=WRAPPER_VERSION,
                           abi=DEFINES["FJ_USER_ABI"], core=ffi.string(lib.fj_version()).decode()), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:40]


# ---------------------------------------------------------------------------------------------- a compiled controller
@dataclass
class Field_:
    name: str
    shape: Tuple[int, ...]   #: () for a scalar, (3,) for fjc_real x[3], ...

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1


@dataclass
class Compiled:
    """One compiled, loaded controller (shared by every joint and run that uses the same text and precision)."""

    key: str
    name: str
    output: str                  #: "switch", "dq" or "duty"
    precision: str
    label: str                   #: the file it was compiled from (for messages)
    fields: List[Field_]
    path: Path                   #: its cache folder
    entry: object = None         #: ``const fj_user_entry *`` (the core's ffi)
    handle: object = field(default=None, repr=False)

    @property
    def n_params(self) -> int:
        return sum(f.size for f in self.fields)

    @property
    def field_names(self) -> List[str]:
        return [f.name for f in self.fields]

    def params_buffer(self, values: dict, where: str):
        """The controller's params struct filled from ``values`` (name -> number or nested list), as caller-owned
        memory of its precision (``double[]`` or ``float[]``), fields in order. Raises ControllerError for a
        parameter it does not declare, a declared one not given, a wrong array length, and (float build) a value
        float cannot hold."""
        check_params(self.fields, values, self.name, self.label, where)
        struct = f"{self.name}_params"
        flat: List[float] = []
        for f in self.fields:
            v = values[f.name]
            a = np.asarray(v, dtype=float)
            if a.shape != f.shape:
                want = "a number" if not f.shape else f"{f.size} values (fjc_real {f.name}" + "".join(
                    f"[{n}]" for n in f.shape) + ")"
                raise ControllerError(f"{where}.params.{f.name} = {v!r}: {struct}.{f.name} takes {want}")
            flat.extend(a.reshape(-1).tolist())
        if self.precision == "float":
            for f, x in zip(_flat_names(self.fields), flat):
                y = float(np.float32(x))
                if (math.isinf(y) and math.isfinite(x)) or (y == 0.0 and x != 0.0):
                    raise ControllerError(f"{where}.params.{f} = {x!r}: not representable in float (precision = "
                                          "'float'); allowed: |value| between 1.2e-38 and 3.4e38, or 0")
        ctype = "double[]" if self.precision == "double" else "float[]"
        return ffi.new(ctype, flat or [0.0])

    def coeffs_buffer(self):
        """Room for its coeffs struct (8-byte aligned)."""
        return ffi.new("double[]", max(1, (int(self.entry.coeffs_bytes) + 7) // 8))


def check_params(fields: List[Field_], values: dict, name: str, label: str, where: str) -> None:
    """``values`` give every field of the params struct, and no other (ControllerError naming the first that
    does not)."""
    names = [f.name for f in fields]
    struct = f"{name}_params"
    unknown = [k for k in values if k not in names]
    if unknown:
        k = unknown[0]
        raise ControllerError(f"{where}.params.{k} = {values[k]!r}: {struct} ({label}) has no field {k!r}; its "
                              f"fields: {', '.join(names) or '(none)'}")
    missing = [n for n in names if n not in values]
    if missing:
        raise ControllerError(f"{where}.params: {', '.join(missing)} not set; {struct} ({label}) declares "
                              f"{', '.join(names)} and every field must be given (params = {{{missing[0]} = ...}})")


def _flat_names(fields: List[Field_]) -> List[str]:
    out = []
    for f in fields:
        if not f.shape:
            out.append(f.name)
        else:
            out.extend(f"{f.name}" + "".join(f"[{i}]" for i in idx) for idx in np.ndindex(*f.shape))
    return out


_loaded: Dict[str, Compiled] = {}
_key_locks: Dict[str, threading.Lock] = {}


def load(code: str, label: str = "<code>", precision: str = "double",
         check: Optional[Callable[[List["Field_"]], None]] = None) -> Compiled:
    """The compiled controller of the C text ``code`` (compiled on a cache miss; ``label`` names its file in
    messages); raises ControllerError with what is wrong. ``check(fields)``, if given, is called with its params
    struct's fields before anything is written to the cache (a scenario's parameters checked against them)."""
    name, output = _declaration(code, label)
    comp = find_compiler()
    key = cache_key(code, precision, comp)
    with _lock:
        got = _loaded.get(key)
        klock = _key_locks.setdefault(key, threading.Lock())
    if got is None:
        with klock:  # one build per key in this process; other processes race through the rename
            got = _loaded.get(key)
            if got is None:
                root = cache_dir()
                final = root / key
                if not (final / "meta.json").is_file():
                    _build(code, label, precision, comp, name, root, final, check)
                got = _open(final, key, label)
                if got.name != name or got.output != output:  # pragma: no cover - a corrupted cache entry
                    raise ControllerError(f"{label}: the cache entry {final} is for {got.name!r} ({got.output}), "
                                          f"not {name!r}; delete it")
                with _lock:
                    _loaded[key] = got
    if got.label != label:  # the same text from another file: messages name this one
        got = dataclasses.replace(got, label=label)
    if check is not None:
        check(got.fields)
    return got


def _declaration(code: str, label: str) -> Tuple[str, str]:
    try:
        return user_declaration(code, label)
    except ValueError as e:
        raise ControllerError(str(e)) from None


def _open(final: Path, key: str, label: str) -> Compiled:
    meta = json.loads((final / "meta.json").read_text())
    c = Compiled(key=key, name=meta["name"], output=meta["output"], precision=meta["precision"], label=label,
                 fields=[Field_(n, tuple(s)) for n, s in meta["fields"]], path=final)
    try:
        c.handle = _uffi.dlopen(str(final / "ctrl.so"), _uffi.RTLD_NOW | _uffi.RTLD_LOCAL)
        addr = getattr(c.handle, ENTRY_SYMBOL)()
    except (OSError, AttributeError) as e:
        raise ControllerError(f"{label}: cannot load its compiled form {final / 'ctrl.so'} ({e}); delete the folder "
                              f"{final} to compile it again") from None
    c.entry = ffi.cast("const fj_user_entry *", int(_uffi.cast("uintptr_t", addr)))
    e = c.entry
    want_bytes = 8 if c.precision == "double" else 4
    if (e.abi != DEFINES["FJ_USER_ABI"] or e.n_params != c.n_params or e.real_bytes != want_bytes
            or ffi.string(e.name).decode() != c.name):  # pragma: no cover - a corrupted cache entry
        raise ControllerError(f"{label}: the compiled form in {final} does not match its description; delete the "
                              "folder to compile it again")
    return c


# ---------------------------------------------------------------------------------------------- building
#: the compiler's messages in plain ASCII (no locale's quotes), whatever the user's locale
_C_LOCALE = dict(LC_ALL="C", LANG="C")


def _run(cmd: List[str], cwd: Path) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600,
                              env=dict(os.environ, **_C_LOCALE))
    except OSError as e:
        raise ControllerError(f"cannot run the C compiler {cmd[0]}: {e}") from None
    except subprocess.TimeoutExpired:
        raise ControllerError(f"the C compiler {cmd[0]} did not finish within 600 s") from None


def diagnostics(stderr: str, label: str, limit: int = 12) -> Tuple[str, List[str]]:
    """The compiler's messages about the user's file: the first error (``file:line:col: error: ...``) and the
    lines worth showing (errors and the notes that go with them, at most ``limit``)."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if re.search(r":\d+(:\d+)?: (fatal )?error:", ln)]
    first = errors[0] if errors else (lines[0] if lines else "(no message)")
    shown = [ln for ln in lines if re.search(r":\d+(:\d+)?: ((fatal )?error|note):", ln)]
    return first, (shown or lines)[:limit]


def _fail(what: str, label: str, proc: subprocess.CompletedProcess, comp: Compiler, hint: str = "") -> None:
    first, shown = diagnostics(proc.stderr, label)
    more = "\n    ".join(shown)
    raise ControllerError(f"controller {label} {what}: {first}{hint}\n  the compiler ({comp.version}) said:\n    {more}")


def _signature_hint(stderr: str, name: str) -> str:
    """The signatures of fjc_user.h, when the compiler's errors are about one of the three functions (missing,
    mistyped) or come from the FJC_USER_CONTROLLER line."""
    errs = "\n".join(ln for ln in stderr.splitlines() if re.search(r": (fatal )?error:|: note: in definition", ln))
    if (re.search(rf"'{name}_(init|reset|step)' undeclared", errs) or "incompatible" in errs
            or "FJC_USER_CONTROLLER" in errs):
        return (f" (a controller defines {name}_init, {name}_reset and {name}_step with the signatures of "
                f"fjc_user.h: fjc_status {name}_init(const {name}_params *, {name}_coeffs *, const fjc_user_env *); "
                f"void {name}_reset(const {name}_params *, const {name}_coeffs *, {name}_state *, const fjc_meas *); "
                f"void {name}_step(const {name}_params *, const {name}_coeffs *, {name}_state *, const fjc_meas *, "
                "fjc_user_out *))")
    return ""


def _build(code: str, label: str, precision: str, comp: Compiler, name: str, root: Path, final: Path,
           check=None) -> None:
    """Compile into a temporary folder of the system's; only a build that succeeded (and whose fields passed
    ``check``) is moved into the cache: a temporary folder there, renamed to the key."""
    work = Path(tempfile.mkdtemp(prefix="flexjoint-ctrl-"))
    try:
        _compile(code, label, precision, comp, name, work, check)
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ControllerError(f"cannot create the controller cache {root}: {e.strerror or e}; set "
                                  "FLEXJOINT_CACHE_DIR to a writable folder") from None
        clean_stale(root)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.{os.getpid()}-", suffix=".tmp", dir=root))
        try:
            for f in ("user.c", "wrapper.c", "ctrl.so", "meta.json"):
                shutil.copy2(work / f, tmp / f)
            try:
                os.rename(tmp, final)
            except OSError:
                if not (final / "meta.json").is_file():  # pragma: no cover - neither ours nor another's
                    raise
                shutil.rmtree(tmp, ignore_errors=True)  # another process or thread finished first: use its entry
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _compile(code: str, label: str, precision: str, comp: Compiler, name: str, tmp: Path, check) -> None:
    fl = flags(precision, comp)
    inc = [f"-I{CTRL_DIR}"]
    (tmp / "user.c").write_text(f'#line 1 "{_c_string(label)}"\n{code}\n', encoding="utf-8")
    # 1. the file alone
    p = _run([comp.path, *fl, *inc, "-fsyntax-only", "user.c"], tmp)
    if p.returncode != 0:
        _fail("does not compile", label, p, comp, _signature_hint(p.stderr, name))
    # 2. its params struct
    p = _run([comp.path, *fl, *inc, "-E", "-P", "user.c"], tmp)
    if p.returncode != 0:  # pragma: no cover - step 1 compiled it
        _fail("does not preprocess", label, p, comp)
    fields = params_fields(p.stdout, name, label)
    if check is not None:
        check(fields)
    # 3. the wrapper with the file, one object, then the shared object
    (tmp / "wrapper.c").write_text(wrapper_source(name, fields), encoding="utf-8")
    p = _run([comp.path, *fl, *inc, "-c", "wrapper.c", "-o", "wrapper.o"], tmp)
    if p.returncode != 0:
        _fail("does not compile with its wrapper", label, p, comp, _signature_hint(p.stderr, name))
    statics = writable_statics(tmp / "wrapper.o")
    if statics:
        raise ControllerError(
            f"controller {label}: it has static or global variables ({', '.join(statics)}); a controller keeps "
            f"what it changes in {name}_state and what it derives in {name}_coeffs, because every joint that runs "
            "it and every run of the process share its code and data (constant tables: declare them const)")
    libdir = str(LIBRARY_PATH.parent)
    p = _run([comp.path, "-shared", "wrapper.o", "-o", "ctrl.so", f"-L{libdir}", "-lflexjoint",
              f"-Wl,-rpath,{libdir}", "-lm"], tmp)
    if p.returncode != 0:
        _fail("does not link", label, p, comp)
    meta = dict(name=name, output=user_declaration(code, label)[1], precision=precision, label=label,
                fields=[[f.name, list(f.shape)] for f in fields], compiler=comp.version, flags=fl)
    (tmp / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")


def _c_string(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


_DECL = re.compile(r"^fjc_real\s+(.+)$", re.S)


def params_fields(preprocessed: str, name: str, label: str) -> List[Field_]:
    """The fields of ``<name>_params`` in the preprocessed text of a controller file: fjc_real scalars and arrays,
    in order. Raises ControllerError when the struct is missing or has another kind of field."""
    struct = f"{name}_params"
    m = re.search(r"typedef\s+struct\s*(?:[A-Za-z_]\w*\s*)?\{([^{}]*)\}\s*" + struct + r"\s*;", preprocessed)
    if not m:
        raise ControllerError(f"controller {label}: no 'typedef struct {{ ... }} {struct};' found; a controller's "
                              f"parameters are one struct of fjc_real fields, e.g. typedef struct {{ fjc_real k_p, "
                              f"k_i; }} {struct}; (fjc_user.h)")
    body = m.group(1)
    for decl in (d.strip() for d in body.split(";")):
        if decl and not _DECL.match(decl):
            raise ControllerError(f"controller {label}: {struct} has the field '{' '.join(decl.split())}'; its fields "
                                  "are fjc_real scalars or arrays only (the float build rounds every one of them), "
                                  "e.g. fjc_real k_p; fjc_real gains[3];")
    f = cffi.FFI()
    try:
        f.cdef(f"typedef double fjc_real; typedef struct {{ {body} }} {struct};")
        fields = f.typeof(struct).fields
    except (cffi.CDefError, cffi.FFIError) as e:
        raise ControllerError(f"controller {label}: cannot read the fields of {struct}: {e}") from None
    out = []
    for fname, fld in fields:
        shape, t = [], fld.type
        while t.kind == "array":
            if t.length is None:
                raise ControllerError(f"controller {label}: {struct}.{fname} is an array without a length")
            shape.append(t.length)
            t = t.item
        out.append(Field_(fname, tuple(shape)))
    return out


def wrapper_source(name: str, fields: List[Field_]) -> str:
    """The generated wrapper of controller ``name`` (one translation unit with the file, which it includes)."""
    n = sum(f.size for f in fields)
    offs, o = [], 0
    for f in fields:
        offs.append(f"typedef char fj_w_offset_of_{f.name}[(offsetof({name}_params, {f.name}) == {o} * "
                    "sizeof(fjc_real)) ? 1 : -1];")
        o += f.size
    size_check = (f"typedef char fj_w_params_are_{n}_fjc_real[(sizeof({name}_params) == {n} * sizeof(fjc_real)) "
                  "? 1 : -1];") if n else ""
    drive_user = _c_string(str(INCLUDE_DIR / "fj_drive_user.h"))
    return f"""/* generated by flexjoint.core.usercode (wrapper {WRAPPER_VERSION}): the table of controller {name}
 * (fj_drive_user.h), in one translation unit with its file so that its step is inlined here */
#include "user.c"
#include <stddef.h>
#include <string.h>
#line 1 "<flexjoint wrapper of {name}>"
#include "{drive_user}"

/* the params struct is the {n} fjc_real values the simulator writes, in this order */
{size_check}
{chr(10).join(offs)}
typedef char fj_w_env_is_fjc_real[(sizeof(fjc_user_env) == FJ_USER_NENV * sizeof(fjc_real)) ? 1 : -1];
typedef char fj_w_meas_is_fjc_real[(sizeof(fjc_meas) == 12 * sizeof(fjc_real)) ? 1 : -1];

static void fj_w_meas(const double *in, fjc_meas *m) {{
    fjc_real *f = (fjc_real *)(void *)m;
    for (int i = 0; i < 12; ++i) f[i] = (fjc_real)in[i];
}}
static int32_t fj_w_init(const void *p, void *c, const double *env) {{
    fjc_user_env e;
    fjc_real *ev = (fjc_real *)(void *)&e;
    for (int i = 0; i < FJ_USER_NENV; ++i) ev[i] = (fjc_real)env[i];
    return {name}_init((const {name}_params *)p, ({name}_coeffs *)c, &e) == FJC_OK ? 0 : 1;
}}
static void fj_w_reset(const void *p, const void *c, void *s, const double *in0) {{
    fjc_meas m;
    fj_w_meas(in0, &m);
    {name}_reset((const {name}_params *)p, (const {name}_coeffs *)c, ({name}_state *)s, &m);
}}
static void fj_w_step(const void *p, const void *c, void *s, const double *in, double *o, int8_t *sc) {{
#ifdef FJC_SINGLE_PRECISION
    fjc_meas mm;
    fj_w_meas(in, &mm);
    const fjc_meas *m = &mm;
#else
    const fjc_meas *m = (const fjc_meas *)(const void *)in;
#endif
    fjc_user_out u;
    memset(&u, 0, sizeof u);
    {name}_step((const {name}_params *)p, (const {name}_coeffs *)c, ({name}_state *)s, m, &u);
    o[0] = (double)u.u_d, o[1] = (double)u.u_q;
    o[2] = (double)u.duty[0], o[3] = (double)u.duty[1], o[4] = (double)u.duty[2];
    o[5] = (double)u.sigma_d, o[6] = (double)u.sigma_q, o[7] = (double)u.i_q_ref, o[8] = (double)u.aux;
    sc[0] = u.s[0], sc[1] = u.s[1], sc[2] = u.s[2], sc[3] = u.clipped;
}}
static const fj_user_entry fj_w_entry = {{FJ_USER_ABI, {name}_output, (int32_t)sizeof(fjc_real), {n},
                                         (int64_t)sizeof({name}_coeffs), (int64_t)sizeof({name}_state), "{name}",
                                         fj_w_init, fj_w_reset, fj_w_step}};
__attribute__((visibility("default"))) const void *{ENTRY_SYMBOL}(void);
const void *{ENTRY_SYMBOL}(void) {{ return &fj_w_entry; }}
"""


def writable_statics(obj: Path) -> List[str]:
    """The writable data symbols (static or global variables) of an object file, by ``nm`` (empty if nm is not
    available)."""
    nm = shutil.which("nm")
    if nm is None:
        return []
    p = subprocess.run([nm, str(obj)], capture_output=True, text=True)
    if p.returncode != 0:
        return []
    out = []
    for ln in p.stdout.splitlines():
        parts = ln.split()
        # the wrapper's own table (fj_w_entry: const, but with relocations, so in .data.rel.ro) is not the user's
        if len(parts) == 3 and parts[1] in "dDbBCgGsS" and not parts[2].startswith((".", "fj_w_")):
            out.append(parts[2].split(".")[0])
    return sorted(set(out))
