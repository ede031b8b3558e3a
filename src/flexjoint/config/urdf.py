"""Serial arms from URDF: parsing, folding fixed and locked joints, checks (docs/serial.md §1).

The parser is `yourdfpy <https://github.com/clemense/yourdfpy>`_ (an extra: ``pip install flexjoint[robots]``): it is
maintained, pure Python on top of lxml, reads every URDF element we need (inertials, joint origins, axes, limits)
into plain numpy arrays, and can skip meshes entirely (``load_meshes=False``), so a URDF loads without its
mesh files or a scene graph. It does not validate the kinematic structure; that is done here, with errors naming
the element.

Folding rule: every fixed joint, and every joint named in ``lock`` (frozen at the position given, 0 by default),
merges its child link into its parent: masses add, the centre of mass is the mass-weighted mean, the inertia is
carried to the common centre of mass by the parallel-axis theorem. The movable joints left (revolute and continuous)
must form one chain from the root link; any other joint type (prismatic, floating, planar) is refused unless locked
(prismatic only). The link a movable joint moves needs an ``<inertial>`` with mass > 0 and a positive-definite
inertia; a link attached by a fixed or locked joint may be massless (a tool frame).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from ..errors import ConfigError

MOVABLE = ("revolute", "continuous")


def _rot(axis: np.ndarray, q: float) -> np.ndarray:
    """Rotation by q about the unit axis (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(q) * K + (1.0 - np.cos(q)) * (K @ K)


def _tf(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


#: largest URDF file read [bytes] (the robots in example-robot-data are below 100 kB)
MAX_URDF_BYTES = 16 * 2**20


def _xml_root(path: Path, where: str):
    """The root element of the URDF at ``path``, parsed strictly: malformed XML is an error naming the line and
    column (yourdfpy would fall back to a recovering parser and return what it could guess), and so are a
    DOCTYPE with entities (no file or network is read through them) and a root element other than <robot>."""
    from lxml import etree

    if not path.is_file():
        raise ConfigError(f"URDF {str(path)!r}: no such file" if not path.exists() else
                          f"URDF {str(path)!r}: not a file")
    try:
        size = path.stat().st_size
        if size > MAX_URDF_BYTES:
            raise ConfigError(f"{where}: {size} bytes; allowed at most {MAX_URDF_BYTES} bytes for a URDF")
        data = path.read_bytes()
    except OSError as e:
        raise ConfigError(f"URDF {str(path)!r}: cannot be read ({e.strerror or e})") from None
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                             remove_blank_text=True)
    try:
        root = etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError as e:
        import re

        line, col = (e.position if e.position else (e.lineno, 0))
        msg = re.sub(r", line \d+, column \d+$", "", str(e.msg or e))
        raise ConfigError(f"{where}: not well-formed XML at line {line}, column {col}: {msg}; nothing was read "
                          "from it") from None
    if root is None:
        raise ConfigError(f"{where}: no XML element in the file")
    if any(isinstance(el, etree._Entity) for el in root.iter()) or (root.getroottree().docinfo.internalDTD is not None):
        raise ConfigError(f"{where}: has a DOCTYPE (entities); a URDF needs none and they are not read")
    if root.tag != "robot":
        raise ConfigError(f"{where}: the root element is <{root.tag}>; allowed: <robot name=\"...\">")
    return root


def _load(path: Path):
    try:
        import yourdfpy
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ConfigError("reading a URDF needs the 'robots' extra: pip install 'flexjoint[robots]' "
                          f"(yourdfpy missing: {e})") from e
    import io

    from lxml import etree

    where = f"URDF {path.name!r}"
    root = _xml_root(path, where)
    if not root.get("name"):
        raise ConfigError(f"{where}: <robot> has no name attribute")
    for tag in ("link", "joint"):
        seen = set()
        for el in root.iter(tag):
            if el.getparent() is not root:
                continue
            name = el.get("name")
            if not name:
                raise ConfigError(f"{where}: a <{tag}> (line {el.sourceline}) has no name attribute")
            if name in seen:
                raise ConfigError(f"{where}: two <{tag}> elements are named {name!r} (the second at line "
                                  f"{el.sourceline}); names must be unique")
            seen.add(name)
    # the tree checked above, handed to yourdfpy as UTF-8 bytes (ASCII would write a non-ASCII attribute name as a
    # character reference, which is not XML, and yourdfpy would fall back to its recovering parser: found by
    # fuzzing); read back strictly first, so that yourdfpy's own strict parse cannot fail
    text = etree.tostring(root, encoding="utf-8")
    try:
        etree.fromstring(text, parser=etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False))
    except etree.XMLSyntaxError as e:  # pragma: no cover - lxml writes what it reads
        raise ConfigError(f"{where}: its XML cannot be written back as XML ({e}); nothing was read from it") from None
    try:
        with np.errstate(all="ignore"):  # a non-finite origin is refused by the checks after, with its name
            return yourdfpy.URDF.load(io.BytesIO(text), build_scene_graph=False, load_meshes=False,
                                      build_collision_scene_graph=False, load_collision_meshes=False).robot
    except RecursionError:
        raise ConfigError(f"{where}: nested too deeply to be read") from None
    except Exception as e:  # noqa: BLE001 - yourdfpy's errors are ValueError, KeyError, TypeError, ...
        raise ConfigError(f"{where} could not be parsed: {type(e).__name__}: {e}") from None


def _finite(where: str, what: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{where}: {what} = {a.tolist()}; allowed: finite numbers")
    return a


def resolve_urdf(path, base_dir=None, field: str = "urdf") -> Path:
    """The URDF file ``path`` names: relative to ``base_dir`` (the scenario file's folder) when given and not
    absolute. ConfigError naming ``field`` when there is no such file."""
    p = Path(str(path)).expanduser()
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    if not p.is_file():
        where = f" (relative paths are taken from the scenario file's folder {str(base_dir)!r})" if base_dir else ""
        raise ConfigError(f"{field} = {str(path)!r}: no such file {str(p)!r}{where}; give the path of a URDF file")
    return p


def parse_urdf(path: Union[str, Path], lock: Union[None, Sequence[str], Mapping[str, float]] = None) -> dict:
    """The serial chain of the URDF at ``path`` as flat per-joint arrays (the fields of
    :class:`~flexjoint.config.plant.SerialArm`), with the joints in ``lock`` frozen and merged."""
    path = Path(path)
    robot = _load(path)
    where = f"URDF {path.name!r}"
    links = {ln.name: ln for ln in robot.links}
    joints = list(robot.joints)
    locks = _locks(lock, where)
    names = {j.name for j in joints}
    for k in locks:
        if k not in names:
            raise ConfigError(f"{where}: lock names joint {k!r}, which the URDF does not have; joints: "
                              f"{sorted(names)}")
    child_of: Dict[str, object] = {}
    children: Dict[str, List] = {n: [] for n in links}
    for j in joints:
        for role, ln in (("parent", j.parent), ("child", j.child)):
            if ln not in links:
                raise ConfigError(f"{where}: joint {j.name!r} names unknown {role} link {ln!r}")
        if j.child in child_of:
            raise ConfigError(f"{where}: link {j.child!r} is the child of two joints ({child_of[j.child].name!r}, "
                              f"{j.name!r})")
        child_of[j.child] = j
        children[j.parent].append(j)
        if j.type not in MOVABLE + ("fixed",):
            if j.type == "prismatic" and j.name in locks:
                continue
            allowed = "revolute, continuous, fixed, or prismatic if locked"
            raise ConfigError(f"{where}: joint {j.name!r} has type {j.type!r}; allowed: {allowed}")
    roots = [n for n in links if n not in child_of]
    if len(roots) != 1:
        raise ConfigError(f"{where}: the links must form one tree with one root link; root links found: {roots}")

    def origin(j) -> np.ndarray:
        if j.origin is None:
            return np.eye(4)
        T = _finite(where, f"joint {j.name!r}: <origin> (as a transform)", j.origin)
        return T

    def axis_of(j) -> np.ndarray:
        a = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float).ravel()
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ConfigError(f"{where}: joint {j.name!r} has <axis xyz=\"{' '.join(f'{x:g}' for x in a)}\">; "
                              "allowed: three finite numbers, not all zero")
        big = float(np.max(np.abs(a)))
        if big == 0.0:
            raise ConfigError(f"{where}: joint {j.name!r} has a zero axis; allowed: three finite numbers, not all "
                              "zero")
        a = a / big  # scaled first: the norm of (1e300, 1e300, 0) or (1e-300, 0, 0) neither overflows nor vanishes
        return a / np.linalg.norm(a)

    def fixed_motion(j) -> np.ndarray:
        """Transform across a fixed or locked joint (origin, then the motion at the lock position)."""
        T = origin(j)
        if j.type == "fixed":
            return T
        v = locks[j.name]
        a = axis_of(j)
        if j.type == "prismatic":
            return T @ _tf(np.eye(3), a * v)
        return T @ _tf(_rot(a, v), np.zeros(3))

    def link_inertial(ln, moved: bool):
        """(mass, com, inertia about com) of a link in its own frame, checked; None if massless."""
        ine = ln.inertial
        if ine is None or ine.mass is None:
            if moved:
                raise ConfigError(f"{where}: link {ln.name!r} has no <inertial> (mass, inertia); a link moved by a "
                                  "joint needs one")
            return None
        m = float(ine.mass)
        if not np.isfinite(m) or m < 0 or (moved and m == 0):
            raise ConfigError(f"{where}: link {ln.name!r} has mass {m!r}; allowed: a finite number > 0")
        if m == 0:
            return None
        T = np.eye(4) if ine.origin is None else _finite(where, f"link {ln.name!r}: inertial <origin>", ine.origin)
        I = np.zeros((3, 3)) if ine.inertia is None else _finite(where, f"link {ln.name!r}: <inertia>", ine.inertia)
        I = 0.5 * (I + I.T)
        ev = np.linalg.eigvalsh(I)
        if not (np.all(np.isfinite(I)) and ev[0] > 0):
            raise ConfigError(f"{where}: link {ln.name!r} has an inertia that is not positive definite "
                              f"(eigenvalues {ev.tolist()}); allowed: a symmetric positive-definite matrix")
        R = T[:3, :3]
        return m, T[:3, 3].copy(), R @ I @ R.T

    def collect(link_name: str, T: np.ndarray, parts: list, moving: list, first: bool):
        """Walk the links rigidly attached to ``link_name`` (frame T in the body frame): their inertials into
        ``parts``, the movable joints leaving them into ``moving`` (with their origin in the body frame). Iterative:
        a chain of thousands of fixed joints does not exhaust the stack."""
        todo = [(link_name, T, first)]
        while todo:
            name, Tl, moved = todo.pop()
            parts.append((link_inertial(links[name], moved), Tl))
            for j in children[name]:
                if j.type in MOVABLE and j.name not in locks:
                    moving.append((j, Tl @ origin(j)))
                else:
                    todo.append((j.child, Tl @ fixed_motion(j), False))

    # the base: the root link and what is fixed to it (its inertials are not used or checked: the base does not move)
    moving: list = []
    ln_root = roots[0]
    _collect_base(links, children, locks, ln_root, np.eye(4), moving, origin, fixed_motion)
    out = dict(joint_names=[], link_names=[], R0=[], p0=[], axis=[], mass=[], com=[], inertia=[],
               lower=[], upper=[], velocity=[], effort=[], continuous=[])
    prev = ln_root
    while moving:
        if len(moving) > 1:
            raise ConfigError(f"{where}: the movable joints form a tree, not a chain: link {prev!r} (with the links "
                              f"fixed to it) carries joints {[j.name for j, _ in moving]}; lock all but one branch")
        j, Tj = moving[0]
        parts, moving = [], []
        collect(j.child, np.eye(4), parts, moving, True)
        with np.errstate(over="ignore", invalid="ignore"):
            m, c, I = _merge([(p, T) for p, T in parts if p is not None])
        if not (np.isfinite(m) and np.all(np.isfinite(c)) and np.all(np.isfinite(I))):
            raise ConfigError(f"{where}: link {j.child!r} with the links fixed to it has mass {m:g} kg, centre of "
                              f"mass {c.tolist()} and an inertia that are not all finite (the sums overflow); "
                              "allowed: finite values")
        out["joint_names"].append(j.name)
        out["link_names"].append(j.child)
        out["R0"].append(Tj[:3, :3].reshape(-1).tolist())
        out["p0"].append(Tj[:3, 3].tolist())
        out["axis"].append(axis_of(j).tolist())
        out["mass"].append(m)
        out["com"].append(c.tolist())
        out["inertia"].append([I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]])
        lim = j.limit
        cont = j.type == "continuous"
        out["continuous"].append(cont)
        # a limit the URDF does not give is no limit: +-inf (a continuous joint has no position limits)
        vals = {}
        for k, none in (("lower", -math.inf), ("upper", math.inf), ("velocity", math.inf), ("effort", math.inf)):
            v = None if lim is None or (cont and k in ("lower", "upper")) else getattr(lim, k, None)
            v = none if v is None else float(v)
            if math.isnan(v) or (k in ("velocity", "effort") and v < 0):
                raise ConfigError(f"{where}: joint {j.name!r} has <limit {k}=\"{v:g}\">; allowed: a number"
                                  f"{' >= 0' if k in ('velocity', 'effort') else ''}")
            vals[k] = v
        if vals["lower"] > vals["upper"]:
            raise ConfigError(f"{where}: joint {j.name!r} has <limit lower=\"{vals['lower']:g}\" upper="
                              f"\"{vals['upper']:g}\">; allowed: lower <= upper")
        for k, v in vals.items():
            out[k].append(v)
        prev = j.child
    if not out["joint_names"]:
        raise ConfigError(f"{where}: no movable (revolute or continuous) joint left after folding fixed and locked "
                          "joints")
    out["name"] = getattr(robot, "name", path.stem) or path.stem
    return out


def _locks(lock, where: str) -> Dict[str, float]:
    """``lock`` (None, joint names, or a mapping name -> position [rad or m]) as a dict name -> finite position."""
    if lock is None:
        return {}
    if isinstance(lock, Mapping):
        items = list(lock.items())
    elif isinstance(lock, (list, tuple, set, frozenset)):
        items = [(k, 0.0) for k in lock]
    else:
        raise ConfigError(f"{where}: lock = {lock!r}; allowed: a list of joint names, or a dict joint name -> "
                          "position")
    out = {}
    for k, v in items:
        if not isinstance(k, str):
            raise ConfigError(f"{where}: lock names {k!r}; allowed: joint names (strings)")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{where}: lock[{k!r}] = {v!r}; allowed: a finite position [rad, or m if prismatic]")
        out[k] = float(v)
    return out


def _collect_base(links, children, locks, name, T, moving, origin, fixed_motion):
    todo = [(name, T)]
    while todo:
        nm, Tl = todo.pop()
        for j in children[nm]:
            if j.type in MOVABLE and j.name not in locks:
                moving.append((j, Tl @ origin(j)))
            else:
                todo.append((j.child, Tl @ fixed_motion(j)))


def _merge(parts):
    """Mass, centre of mass and inertia about it of rigidly joined parts ((m, c, I) in frames T of the body)."""
    m = sum(p[0] for p, _ in parts)
    c = sum(p[0] * (T[:3, :3] @ p[1] + T[:3, 3]) for p, T in parts) / m
    I = np.zeros((3, 3))
    for (mk, ck, Ik), T in parts:
        R = T[:3, :3]
        d = R @ ck + T[:3, 3] - c
        I += R @ Ik @ R.T + mk * (d @ d * np.eye(3) - np.outer(d, d))
    return m, c, I


def align_z(R0: np.ndarray, p0: np.ndarray, axis: np.ndarray, com: np.ndarray, inertia: np.ndarray):
    """The same chain with every body frame turned so that its joint axis is +z (the serial arm's fast form of the
    joint rotation; M, bias and forward dynamics do not depend on the body frames). Arrays per joint: R0 (n, 3, 3),
    p0 (n, 3), axis (n, 3), com (n, 3), inertia (n, 3, 3); returns new arrays in the same shapes."""
    n = len(axis)
    R0, p0, com, inertia = R0.copy(), p0.copy(), com.copy(), inertia.copy()
    ax = np.tile([0.0, 0.0, 1.0], (n, 1))
    for i in range(n):
        a = axis[i]
        if np.array_equal(a, [0.0, 0.0, 1.0]):
            continue
        # Ra: a rotation with Ra e_z = a (the shortest one; a half turn about x for a = -z)
        z = np.array([0.0, 0.0, 1.0])
        v = np.cross(z, a)
        s, cth = np.linalg.norm(v), float(z @ a)
        Ra = np.diag([1.0, -1.0, -1.0]) if s < 1e-15 and cth < 0 else _rot(v / s, np.arctan2(s, cth)) if s > 0 \
            else np.eye(3)
        R0[i] = R0[i] @ Ra
        com[i] = Ra.T @ com[i]
        inertia[i] = Ra.T @ inertia[i] @ Ra
        if i + 1 < n:
            R0[i + 1] = Ra.T @ R0[i + 1]
            p0[i + 1] = Ra.T @ p0[i + 1]
    return R0, p0, ax, com, inertia


#: how close [-] a rotation's entries must be to 0 and +-1 to be taken for a signed permutation
SNAP = 1e-14


def snap_permutation(R: np.ndarray) -> np.ndarray:
    """R itself, or the signed permutation matrix it equals to within :data:`SNAP` per entry (URDF frames turned by
    multiples of 90 degrees carry cos(pi/2) = 6e-17 from the decimal angle): the C core then turns vectors and
    inertias by index shuffles (docs/serial.md §3). Changes the model by at most 1e-14 per entry."""
    P = np.round(R)
    if np.all(np.isin(P, (-1.0, 0.0, 1.0))) and np.all(np.abs(P).sum(axis=0) == 1) and \
            np.all(np.abs(P).sum(axis=1) == 1) and np.max(np.abs(R - P)) <= SNAP:
        return P + 0.0  # no negative zeros
    return R
