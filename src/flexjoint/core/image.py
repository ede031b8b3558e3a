"""The C model of a scenario as plain data, for the FMU exporter (:mod:`flexjoint.export`, docs/fmi.md).

:func:`model_image` builds the scenario's ``fj_model`` exactly as :class:`~flexjoint.core.build._Built` fills it for
:func:`flexjoint.simulate`, lets ``fj_model_init`` accept it, and returns its bytes with what an FMU binary needs to
use them in another process: the arrays its pointers point into (reference tables, open-loop drive tables) and a
relocation list, found without knowing the struct layout (every pointer-sized word of the model that holds the
address of one of those arrays). Everything else an FMU needs to know about the layout (where a tunable parameter,
an input or an output lives) is asked of cffi here, by field path: the functions below are the one place that names
fields of ``fj_model`` and ``fj_data`` for the exporter.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

from ..config.controllers import FOC, SME
from ..config.plant import ExternalArm
from ..config.scenario import Scenario
from ..errors import ConfigError, FlexjointError
from ._core import INCLUDE_DIR, NREC, ffi, lib
from .build import RESOLVE, _Built, _raise_rejected, sme_params
from .enums import DRIVE_KINDS, REC_VARS

#: joint parameters an FMU may tune: name -> (its place in fj_model, with the joint index at "j"; meaning). The
#: bus voltage and the device losses are the joint's inverter's (fj_plant.inverter[j]); its carrier (f_pwm, updates,
#: dead time) is not tunable: its timing is derived once and the inverter's state follows it.
JOINT_PARAMS = {
    "k": (("plant", "joint", "j", "k"), "joint stiffness"),
    "d": (("plant", "joint", "j", "d"), "joint damping"),
    "U0": (("plant", "inverter", "j", "U0"), "inverter phase voltage, half the DC bus (u_k = +/- U0)"),
    "V0": (("plant", "inverter", "j", "loss", "V0"), "inverter device threshold voltage (conduction loss)"),
    "r_on": (("plant", "inverter", "j", "loss", "r_on"), "inverter device on-state resistance (conduction loss)"),
    "E_sw": (("plant", "inverter", "j", "loss", "E_sw"), "inverter switching energy per transition at U_ref, I_ref"),
}


@dataclass
class ModelImage:
    """``fj_model`` of a scenario as bytes (pointers zeroed), with what relocates them."""

    model: bytes
    tables: bytes                       #: the arrays the model's pointers point into, each 8-byte aligned
    relocations: List[Tuple[int, int]]  #: (byte offset of a pointer in the model, byte offset of its target)
    relocated_fields: List[str]         #: the pointer fields relocated, by C path (for messages and docs)
    x0: List[float]                     #: the initial state (6 n values, fj_data_reset's x0)
    n: int
    T_s: float
    sizeof_model: int = field(default_factory=lambda: ffi.sizeof("fj_model"))
    sizeof_data: int = field(default_factory=lambda: ffi.sizeof("fj_data"))
    nrec: int = NREC
    version: str = field(default_factory=lambda: ffi.string(lib.fj_version()).decode())


def _params_tag(ptype: str) -> str:
    """The short name of a drive's params type in messages: ``fj_open_params`` -> ``open``."""
    t = re.sub(r"^fjc?_", "", ptype)
    return re.sub(r"_params$", "", t)


def _walk_pointers(t, path: str, off: int, in_union: bool, out: List[Tuple[str, int, bool]]) -> None:
    if t.kind in ("struct", "union"):
        for name, f in t.fields:
            _walk_pointers(f.type, f"{path}.{name}" if path else name, off + f.offset,
                           in_union or t.kind == "union", out)
    elif t.kind == "array":
        size = ffi.sizeof(t.item)
        for i in range(t.length):
            _walk_pointers(t.item, f"{path}[{i}]", off + i * size, in_union, out)
    elif t.kind == "pointer":
        out.append((path, off, in_union))


def _pointer_fields(drive_types: Dict[int, str]) -> List[Tuple[str, int, bool]]:
    """Every pointer field of fj_model: (C path, byte offset, inside a union). A drive slot's parameters are opaque
    storage in C (``fj_drive_params``); slot j is walked as the struct its kind names (``drive_types[j]``), its
    fields named ``drive[j].p.<short type name>.<field>``."""
    out: List[Tuple[str, int, bool]] = []
    _walk_pointers(ffi.typeof("fj_model"), "", 0, False, out)
    for j, ptype in drive_types.items():
        _walk_pointers(ffi.typeof(ptype), f"drive[{j}].p.{_params_tag(ptype)}",
                       ffi.offsetof("fj_model", "drive", j, "p"), False, out)
    return out


def model_image(sc: Scenario, external_references: bool) -> ModelImage:
    """The scenario's model as :class:`ModelImage`. ``external_references``: every joint's reference becomes
    ``FJ_REF_EXTERNAL`` (the FMU's torque-reference inputs, written into ``fj_data.ref_ext``). One record row per
    sample (``record_every`` = 1; it changes only what is recorded, not the run), as the FMU records its outputs.

    What ``fj_model_init`` saw (``fj_model.seen``: the kinds and the reference tables' addresses, which every entry
    point checks again) belongs to the process that ran it: it is zeroed here, and the FMU runs ``fj_model_init``
    on the model once its pointers are relocated (csrc/fmi/fj_fmu.c, ``restart``)."""
    b = _Built(sc, record=False)
    m, d = b.m, b.d
    if external_references:
        for j in range(b.n):
            r = m.ref[j]
            r.kind = lib.FJ_REF_EXTERNAL
            r.table = ffi.NULL
            r.n_table = 0
    m.record_every = 1
    st = lib.fj_model_init(m, d)
    if st != lib.FJ_OK:  # pragma: no cover - _Built accepted the same model
        _raise_rejected(d.err, st)
    raw = bytearray(ffi.buffer(m))
    seen_at, seen_size = ffi.offsetof("fj_model", "seen"), ffi.sizeof("fj_model_seen")
    raw[seen_at: seen_at + seen_size] = bytes(seen_size)
    # the arrays the model points into, concatenated (8-byte aligned), and every pointer-sized word of the model
    # that holds an address inside one of them
    psize = ffi.sizeof("void *")
    arrays = []
    blob = bytearray()
    for a in b.keep:
        a = np.ascontiguousarray(a)
        addr = int(ffi.cast("uintptr_t", ffi.from_buffer(a)))
        arrays.append((addr, a.nbytes, len(blob)))
        blob += a.tobytes()
        blob += b"\0" * (-len(blob) % 8)
    words = np.frombuffer(bytes(raw[: len(raw) - len(raw) % psize]), dtype=np.uint64 if psize == 8 else np.uint32)
    relocs: Dict[int, int] = {}
    for addr, nbytes, at in arrays:
        for w in np.nonzero((words >= addr) & (words < addr + max(nbytes, 1)))[0]:
            relocs[int(w) * psize] = at + int(words[w]) - addr
    fields = _pointer_fields({j: DRIVE_KINDS[c.type].params_type for j, c in enumerate(sc.controllers)
                              if DRIVE_KINDS[c.type].params_type})
    names = {off: path for path, off, _ in fields}
    # a pointer outside a union that is set but points at nothing the exporter knows cannot travel
    for path, off, in_union in fields:
        value = int.from_bytes(raw[off: off + psize], "little")
        if value and off not in relocs and not in_union:
            raise ConfigError(f"cannot export the scenario: the model's pointer {path} points at memory the "
                              "exporter does not know (only reference and drive tables are relocated)")
    for off in relocs:
        raw[off: off + psize] = b"\0" * psize
        if off % 8:
            raise FlexjointError(f"model offset {off}: a table pointer that is not 8-byte aligned")
    return ModelImage(model=bytes(raw), tables=bytes(blob), relocations=sorted(relocs.items()),
                      relocated_fields=[names.get(o, f"word at offset {o}") for o in sorted(relocs)],
                      x0=[float(v) for v in b.x0], n=b.n, T_s=float(m.T_s))


# ---------------------------------------------------------------------------------------------- where things live
def _leaf_type(root: str, path: tuple):
    t = ffi.typeof(root)
    for p in path:
        if isinstance(p, int):
            t = t.item
        else:
            t = dict(t.fields)[p].type
    return t


def _double_offset(root: str, path: tuple) -> int:
    t = _leaf_type(root, path)
    if t.cname != "double":  # pragma: no cover - a layout change the exporter must follow
        raise FlexjointError(f"{root}.{'.'.join(map(str, path))} is a {t.cname}, not a double")
    return ffi.offsetof(root, *path)


def joint_param_offset(name: str, j: int) -> int:
    """Byte offset in fj_model of the tunable joint parameter ``name`` (a key of :data:`JOINT_PARAMS`) of joint j."""
    return _double_offset("fj_model", tuple(j if p == "j" else p for p in JOINT_PARAMS[name][0]))


def joint_param_value(sc: Scenario, name: str, j: int) -> float:
    """The scenario's value of the tunable joint parameter ``name`` of joint j (as the marshalling writes it)."""
    jp = sc.plant.joints[j]
    inv = jp.inverter
    return float({"k": jp.k, "d": jp.d, "U0": inv.U0, "V0": inv.V0, "r_on": inv.r_on, "E_sw": inv.E_sw}[name])


def drive_params(sc: Scenario, j: int) -> List[Tuple[str, float, int]]:
    """The double parameters of joint j's drive slot as the marshalling fills them (the controller's ``c_params()``,
    or its resolver's where plant data is needed): (name, value, byte offset in fj_model), the name the path of
    nested keys joined by '.', without T_s (set from the settings). The slot's storage is opaque in C: the offsets
    are those of the params struct the drive table names for the kind (``DRIVE_KINDS[kind].params_type``, the type
    ``core.build.drive_params`` fills), from the start of ``drive[j].p``."""
    c = sc.controllers[j]
    ptype = DRIVE_KINDS[c.type].params_type
    if ptype is None:
        return []
    base = ffi.offsetof("fj_model", "drive", j, "p")
    params = RESOLVE[c.type](c, sc.plant, j) if c.type in RESOLVE else c.c_params()
    out = []

    def walk(d, keys):
        for k, v in d.items():
            if k == "T_s":
                continue
            if isinstance(v, dict):
                walk(v, keys + (k,))
            elif isinstance(v, float) and not isinstance(v, bool):
                path = keys + (k,)
                if _leaf_type(ptype, path).cname == "double":
                    out.append((".".join(path), v, base + ffi.offsetof(ptype, *path)))

    walk(params, ())
    return out


def ref_input_offset(j: int, name: str) -> int:
    """Byte offset in fj_data of joint j's external reference field ``name`` (tau_d, tau_d_dot, tau_d_ddot)."""
    return _double_offset("fj_data", ("ref_ext", j, name))


def arm_acceleration_offset(j: int) -> int:
    """Byte offset in fj_model of the external arm's held link acceleration of joint j (``arm.qdd_ext[j]``)."""
    return _double_offset("fj_model", ("plant", "arm", "qdd_ext", j))


def state_offset(index: int) -> int:
    """Byte offset in fj_data of the state entry x[index] (layout docs/model.md §1: x[i n + j])."""
    return _double_offset("fj_data", ("x", index))


def accumulator_offset(j: int, name: str) -> int:
    """Byte offset in fj_data of joint j's full-rate accumulator ``name`` (fj_accum, e.g. e_inv)."""
    return _double_offset("fj_data", ("acc", j, name))


def record_index(name: str, j: int, n: int) -> int:
    """Index in a record row of the recorded variable ``name`` (fj_rec_var) of joint j: var n + j."""
    return REC_VARS.index(name) * n + j


# ---------------------------------------------------------------------------------------------- drive mode
def drive_mode_scenario(sc: Scenario) -> Tuple[Scenario, List[str]]:
    """The scenario with its arm replaced by the external arm (the link side from a co-simulation host): what the
    arm determined is resolved first (the SME's nominal model a_hat, b_hat from the planar arm), then the arm and
    the joints' link friction are dropped (both belong to the host's model). Returns the scenario and notes naming
    what was dropped or fixed."""
    if isinstance(sc.plant.arm, ExternalArm):
        return sc, []
    data = sc.model_dump()
    notes = [f"arm {sc.plant.arm.kind!r} replaced by the external arm: the host's model has the link side"]
    for j, c in enumerate(sc.controllers):
        for cfg, d in ((c, data["controllers"][j]), (getattr(c, "sme", None) if isinstance(c, FOC) else None,
                                                     data["controllers"][j].get("sme"))):
            if not isinstance(cfg, SME) or (cfg.a_hat is not None and cfg.b_hat is not None):
                continue
            if isinstance(c, FOC) and c.outer != "sme":
                continue
            p = sme_params(cfg, sc.plant, j)
            d["a_hat"], d["b_hat"] = p["a_hat"], p["b_hat"]
            notes.append(f"controllers[{j}]: the SME's nominal model fixed from the arm: a_hat = {p['a_hat']:.6g}, "
                         f"b_hat = {p['b_hat']:.6g}")
    for j, jp in enumerate(data["plant"]["joints"]):
        for k in ("k_v", "k_c"):
            if jp[k] != 0.0:
                notes.append(f"plant.joints[{j}].{k} = {jp[k]:g} dropped: link friction belongs to the host's model")
                jp[k] = 0.0
    data["plant"]["arm"] = dict(kind="external", n=sc.plant.n)
    return Scenario.build(data), notes


# ---------------------------------------------------------------------------------------------- the C sources
def core_sources() -> Tuple[Path, List[Tuple[str, str, List[str]]], List[str]]:
    """The C sources installed with the loaded core (``csrc/`` next to its ``include/``, with the drive table
    CMake generates as ``generated/fj_drive_table.c`` in it: CMakeLists.txt's install rules) and its manifest:
    (folder, [(target, source path relative to csrc/, compile definitions)], FJ_COPTS). Raises FlexjointError if
    they are missing or do not match the headers the core was loaded from."""
    root = INCLUDE_DIR.parent / "csrc"
    manifest = root / "fj_sources.txt"
    if not manifest.is_file():
        raise FlexjointError(f"the C sources of the core are not installed ({manifest} is missing); rebuild the "
                             "core: `make dev` in a source tree, or reinstall the package")
    sources, copts = [], []
    for line in manifest.read_text().splitlines():
        parts = line.split("\t")
        if parts[0] == "copts":
            copts = [c for c in parts[1].split(";") if c]
            continue
        if len(parts) != 3:
            raise FlexjointError(f"{manifest}: unreadable line {line!r}; rebuild the core")
        target, defs, files = parts
        for f in files.split(";"):
            if f:
                sources.append((target, Path(f).as_posix(), [x for x in defs.split(";") if x]))
    for h in INCLUDE_DIR.glob("*.h"):
        installed = [p for p in root.rglob(h.name)]
        if not installed or installed[0].read_bytes() != h.read_bytes():
            raise FlexjointError(f"the installed C sources ({root}) do not match the header {h} the core was loaded "
                                 "from; rebuild the core (make dev) so both come from one build")
    return root, sources, copts


__all__ = ["ModelImage", "model_image", "joint_param_offset", "drive_params", "ref_input_offset",
           "arm_acceleration_offset", "state_offset", "accumulator_offset", "record_index", "drive_mode_scenario",
           "core_sources", "JOINT_PARAMS", "joint_param_value"]
