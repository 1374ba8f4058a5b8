"""The LIGGGHTS input script of a scene, as lists of command lines.

Every function returns command lines built with :mod:`.render`, so every name and number is
validated on the way in. The layout of the script (what is sent, in which order):

1. :func:`header` + :func:`create_box` (or ``read_restart``): units, atom style, box;
2. :func:`physics`: neighbour search, materials per atom type, the pair style, walls, gravity,
   the integrator (re-sent after a ``read_restart``, which keeps only atoms and histories);
3. :func:`create_bodies`: one ``create_atoms single`` and one ``set atom`` per body;
4. :func:`external_force`: a group and an ``addforce`` fix per body with an external force.

Atom types: :func:`material_types` (the materials in use first); bodies and walls take the type
of their material.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ...errors import ConfigError
from ...scene import Bodies, CylinderWall, ExternalForce, PlaneWall, Scene
from .render import integer, line, name, num, nums

#: Fix / group / compute identifiers used in the script (prefixes keep them apart from user names).
WALL_FIX_PREFIX = "gfw_"
FORCE_FIX_PREFIX = "gff_"
BODY_GROUP_PREFIX = "gfb_"

#: LIGGGHTS 3.8 refuses restitution coefficients at or below this value.
MIN_RESTITUTION = 0.05

# Friction/restitution written for material pairs the scene leaves undefined. Scene validation
# guarantees such pairs never touch (both are walls, or no body of that material exists).
_UNUSED_FRICTION = 0.0
_UNUSED_RESTITUTION = 0.5

#: ``neigh_modify contact_distance_factor``: LIGGGHTS 3.8.0 zeroes a bead pair's shear history
#: (its tangential model's "surfaces close" branch) only for a pair closer than this factor times
#: the radius sum; at its default of 1 no pair is ever that close without touching, so a pair
#: that comes apart keeps its old spring for as long as it stays in the neighbour list and starts
#: its next contact from it (docs/liggghts.md, "Where the engines differed"). Any factor above 1
#: gives the model's semantics, the history zeroed the step the contact opens, as long as no pair
#: crosses the zone, (factor - 1) times the radius sum, in one step: 0.1 mm for two 5 mm beads,
#: 100 m/s at dt = 1e-6 s. The neighbour cutoff grows by the same zone (2 % of the radius sum).
CONTACT_DISTANCE_FACTOR = 1.02


def material_types(scene: Scene) -> dict[str, int]:
    """Material name -> LIGGGHTS atom type (1-based).

    The materials of the scene's bodies and walls come first, in the order of
    ``scene.materials``, then the others: LIGGGHTS stops at the first run ("Atom types must start
    from 1 for granular simulations") unless the smallest type in use by an atom or a wall is 1.
    Always called with the simulator's first scene, so the numbering holds for the whole run.
    """
    used = {*scene.bodies.materials, *(w.material for w in scene.walls)}
    order = [m for m in scene.materials if m in used] + [m for m in scene.materials if m not in used]
    return {m: k + 1 for k, m in enumerate(order)}


def header() -> list[str]:
    """Commands that must come before the box exists."""
    return [
        line("units si"),
        line("atom_style granular"),
        # 'map array' lets commands and dumps address atoms by id.
        line("atom_modify map array"),
        # Shrink-wrapped with a minimum: atoms never get lost through the box faces.
        line("boundary m m m"),
        # Tangential history requires newton off in LIGGGHTS.
        line("newton off"),
        line("communicate single vel yes"),
    ]


def create_box(lo: Sequence[float], hi: Sequence[float], n_types: int) -> list[str]:
    """A block region and ``create_box`` with ``n_types`` atom types."""
    return [
        line("region gf_box block", num(lo[0], "box xlo"), num(hi[0], "box xhi"), num(lo[1], "box ylo"),
             num(hi[1], "box yhi"), num(lo[2], "box zlo"), num(hi[2], "box zhi"), "units box"),
        line("create_box", integer(n_types, "number of atom types", 1), "gf_box"),
    ]


def box_for(scene: Scene, bodies: Bodies, skin: float) -> tuple[np.ndarray, np.ndarray]:
    """A box around the bodies and the walls' finite extents (the z top grows on insertion)."""
    pts_lo, pts_hi = [], []
    if len(bodies):
        pts_lo.append((bodies.positions - bodies.radii[:, None]).min(axis=0))
        pts_hi.append((bodies.positions + bodies.radii[:, None]).max(axis=0))
    for w in scene.walls:
        if isinstance(w, CylinderWall):
            c = np.array([w.center[0], w.center[1], np.nan])
            pts_lo.append(c - [w.radius, w.radius, 0.0])
            pts_hi.append(c + [w.radius, w.radius, 0.0])
        elif isinstance(w, PlaneWall):
            p = np.full(3, np.nan)
            k = "xyz".index(plane_axis(w))
            p[k] = w.point[k]
            pts_lo.append(p)
            pts_hi.append(p)
    if not pts_lo:
        return np.full(3, -0.01), np.full(3, 0.01)
    lo = np.nanmin(np.array(pts_lo), axis=0)
    hi = np.nanmax(np.array(pts_hi), axis=0)
    lo = np.where(np.isnan(lo), -0.01, lo)
    hi = np.where(np.isnan(hi), 0.01, hi)
    margin = max(4.0 * skin, 1e-3)
    lo, hi = lo - margin, hi + margin
    hi = np.maximum(hi, lo + 2 * margin)
    return lo, hi


def change_box(lo: Sequence[float], hi: Sequence[float]) -> list[str]:
    """Grow the box (before inserting bodies outside it: ``create_atoms`` skips those)."""
    return [line("change_box all x final", num(lo[0], "box xlo"), num(hi[0], "box xhi"),
                 "y final", num(lo[1], "box ylo"), num(hi[1], "box yhi"),
                 "z final", num(lo[2], "box zlo"), num(hi[2], "box zhi"), "units box")]


def physics(scene: Scene, dt: float, skin: float) -> list[str]:
    """Neighbour search, materials, contact model, walls, gravity and integrator."""
    types = material_types(scene)
    mats = [scene.materials[m] for m in sorted(types, key=types.__getitem__)]  # in type order
    n = len(mats)
    out = [
        line("neighbor", num(skin, "skin"), "bin"),
        line("neigh_modify delay 0 contact_distance_factor", num(CONTACT_DISTANCE_FACTOR, "contact distance factor")),
        # LIGGGHTS refuses Young's moduli outside [5e6, 1e9] Pa in SI units unless told that
        # particles may be hard (real glass, steel) or soft (softened scenes for cheap runs).
        line("hard_particles yes"),
        line("soft_particles yes"),
        line("fix gf_m1 all property/global youngsModulus peratomtype",
             nums([m.youngs_modulus for m in mats], "youngs_modulus")),
        line("fix gf_m2 all property/global poissonsRatio peratomtype",
             nums([m.poisson_ratio for m in mats], "poisson_ratio")),
    ]
    rest, fric = [], []
    for a in mats:
        for b in mats:
            key = (a.name, b.name) if a.name <= b.name else (b.name, a.name)
            props = scene.pairs.get(key)
            if props is not None and not props.restitution > MIN_RESTITUTION:
                # LIGGGHTS 3.8 stops at the first run with "0.05 < coefficientRestitution <= 1
                # required"; say so before anything starts.
                raise ConfigError(f"material pair ({key[0]}, {key[1]}): restitution {props.restitution!r} is not "
                                  f"supported by LIGGGHTS 3.8, which requires {MIN_RESTITUTION} < restitution <= 1")
            rest.append(_UNUSED_RESTITUTION if props is None else props.restitution)
            fric.append(_UNUSED_FRICTION if props is None else props.friction)
    out += [
        line("fix gf_m3 all property/global coefficientRestitution peratomtypepair", integer(n, "types", 1),
             nums(rest, "restitution")),
        line("fix gf_m4 all property/global coefficientFriction peratomtypepair", integer(n, "types", 1),
             nums(fric, "friction")),
        line("pair_style gran model hertz tangential history"),
        line("pair_coeff * *"),
        line("timestep", num(dt, "dt")),
    ]
    for wall in scene.walls:
        out.append(wall_fix(wall, types))
    g = np.array(scene.gravity, dtype=float)
    g_mag = float(np.linalg.norm(g))
    if g_mag > 0.0:
        out.append(line("fix gf_gravity all gravity", num(g_mag, "gravity magnitude"), "vector",
                        nums(g / g_mag, "gravity direction")))
    out += [
        line("fix gf_nve all nve/sphere"),
        line("thermo_style custom step atoms ke"),
        line("thermo_modify norm no"),
        line("thermo 0"),
    ]
    return out


def wall_fix(wall: PlaneWall | CylinderWall, types: dict[str, int]) -> str:
    """A primitive ``wall/gran`` fix storing each atom's force from the wall (``store_force``)."""
    fix = WALL_FIX_PREFIX + name(wall.name, "wall name")
    wtype = integer(types[name(wall.material, f"wall {wall.name!r} material")], "wall type", 1)
    common = ["fix", fix, "all wall/gran model hertz tangential history primitive type", wtype]
    if isinstance(wall, PlaneWall):
        axis = plane_axis(wall)
        offset = wall.point["xyz".index(axis)]
        return line(*common, f"{axis}plane", num(offset, f"wall {wall.name!r} position"), "store_force yes")
    if isinstance(wall, CylinderWall):
        return line(*common, "zcylinder", num(wall.radius, f"wall {wall.name!r} radius"),
                    num(wall.center[0], f"wall {wall.name!r} centre x"),
                    num(wall.center[1], f"wall {wall.name!r} centre y"), "store_force yes")
    raise ConfigError(f"wall {wall!r}: unsupported wall type {type(wall).__name__}")


def plane_axis(wall: PlaneWall) -> str:
    """``"x"``, ``"y"`` or ``"z"``: LIGGGHTS primitive planes are normal to a coordinate axis."""
    n = np.abs(np.array(wall.normal))
    k = int(np.argmax(n))
    if not math.isclose(float(n[k]), 1.0, rel_tol=0.0, abs_tol=1e-12):
        raise ConfigError(f"wall {wall.name!r}: normal {wall.normal} is not along x, y or z; the LIGGGHTS "
                          "backend supports only axis-aligned planes (primitive walls)")
    return "xyz"[k]


def create_bodies(bodies: Bodies, ids: Sequence[int], scene: Scene) -> list[str]:
    """``create_atoms single`` + ``set atom`` for each body (``ids``: the ids LIGGGHTS will assign).

    The mass follows from diameter and density in LIGGGHTS (``set`` applies them in order).
    """
    types = material_types(scene)
    out = []
    for k in range(len(bodies)):
        where = f"body {k}"
        atom = integer(int(ids[k]), f"{where} id", 1)
        t = integer(types[name(bodies.materials[k], f"{where} material")], f"{where} type", 1)
        x, v, w = bodies.positions[k], bodies.velocities[k], bodies.angular_velocities[k]
        out.append(line("create_atoms", t, "single", nums(x, f"{where} position"), "units box"))
        out.append(line("set atom", atom, "diameter", num(2.0 * bodies.radii[k], f"{where} diameter"),
                        "density", num(scene.materials[bodies.materials[k]].density, f"{where} density"),
                        "vx", num(v[0], f"{where} vx"), "vy", num(v[1], f"{where} vy"),
                        "vz", num(v[2], f"{where} vz"),
                        "omegax", num(w[0], f"{where} omegax"), "omegay", num(w[1], f"{where} omegay"),
                        "omegaz", num(w[2], f"{where} omegaz")))
    return out


def time_expression(t0: float, step0: int, dt: float) -> str:
    """LIGGGHTS formula of the simulated time ``t0 + (step - step0) dt`` (matches the simulator's clock)."""
    return f"({num(t0, 'time origin')}+(step-{integer(step0, 'step origin')})*{num(dt, 'dt')})"


def external_force(force: ExternalForce, atom_id: int, t0: float, step0: int, dt: float,
                   defined: bool) -> list[str]:
    """Group, ramp variables and ``addforce`` fix of one body's external force.

    ``F(t) = constant + rate * max(t - start, 0)``; LIGGGHTS has no two-argument ``max``, so the
    ramp is written ``(u + abs(u)) / 2``, which is exact in floating point. With ``defined``
    (the fix exists) only the variables are redefined: an equal-style variable may be redefined
    between runs, and the fix picks up the new formula without a new set-up of the run.
    """
    body = name(force.body, "external force body")
    group = BODY_GROUP_PREFIX + body
    fix = FORCE_FIX_PREFIX + body
    out = [] if defined else [line("group", group, "id", integer(atom_id, f"id of body {body!r}", 1))]
    u = f"({time_expression(t0, step0, dt)}-({num(force.start_time, 'start_time')}))"
    names = []
    for c, axis in enumerate("xyz"):
        var = f"{fix}_{axis}"
        names.append(f"v_{var}")
        out.append(line("variable", var, "equal",
                        f"({num(force.constant[c], 'constant')})+({num(force.rate[c], 'rate')})*({u}+abs({u}))/2"))
    if not defined:
        out.append(line("fix", fix, group, "addforce", *names))
    return out


def remove_force(body: str) -> list[str]:
    """Commands that take a body's external force fix and group away (before deleting the body)."""
    body = name(body, "body name")
    return [line("unfix", FORCE_FIX_PREFIX + body), line("group", BODY_GROUP_PREFIX + body, "delete")]
