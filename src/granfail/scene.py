"""The scene: what exists in a simulation, as validated, backend-independent data.

A :class:`Scene` holds materials, the pair table (friction and restitution per material pair),
spherical bodies, walls, gravity and external forces on named bodies. It is validated when it is
constructed: a scene that exists is one every backend can run. Scenes load from and save to TOML
(:func:`Scene.from_toml`, :meth:`Scene.to_toml`); unknown keys are errors that name the key.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import ConfigError
from .physics import sphere_mass
from .snapshot import KIND_NAMES, kind_code

# Names reach external programs (LIGGGHTS input scripts), so they are restricted to a safe set.
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")


def check_name(value: Any, what: str) -> str:
    """Return ``value`` if it is a safe identifier, else raise :class:`ConfigError`."""
    if not isinstance(value, str) or not _NAME_RE.match(value):
        raise ConfigError(f"{what} {value!r} is not a valid name: use a letter followed by up to 63 "
                          "letters, digits or underscores")
    return value


def check_real(value: Any, what: str, *, low: float | None = None, high: float | None = None,
               low_open: bool = False, high_open: bool = False) -> float:
    """Return ``value`` as a finite float inside the stated bounds, else raise ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{what} must be finite, got {value!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise ConfigError(f"{what} = {v!r} must be {'>' if low_open else '>='} {low!r}")
    if high is not None and (v > high or (high_open and v == high)):
        raise ConfigError(f"{what} = {v!r} must be {'<' if high_open else '<='} {high!r}")
    return v


def check_vector(value: Any, what: str, size: int = 3) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``size`` finite floats, else raise ConfigError."""
    try:
        items = list(value)
    except TypeError:
        raise ConfigError(f"{what} must be a list of {size} numbers, got {value!r}") from None
    if len(items) != size:
        raise ConfigError(f"{what} must have {size} components, got {len(items)}: {value!r}")
    return tuple(check_real(x, f"{what}[{k}]") for k, x in enumerate(items))


@dataclass(frozen=True)
class Material:
    """An elastic material.

    Parameters
    ----------
    name : str
        Identifier (letters, digits, underscores).
    youngs_modulus : float
        Young's modulus in Pa (> 0).
    poisson_ratio : float
        Poisson's ratio, in (-1, 0.5).
    density : float
        Density in kg/m^3 (> 0); walls ignore it.
    """

    name: str
    youngs_modulus: float
    poisson_ratio: float
    density: float

    def __post_init__(self) -> None:
        check_name(self.name, "material name")
        where = f"material {self.name!r}:"
        object.__setattr__(self, "youngs_modulus",
                           check_real(self.youngs_modulus, f"{where} youngs_modulus", low=0.0, low_open=True))
        object.__setattr__(self, "poisson_ratio",
                           check_real(self.poisson_ratio, f"{where} poisson_ratio", low=-1.0, high=0.5,
                                      low_open=True, high_open=True))
        object.__setattr__(self, "density",
                           check_real(self.density, f"{where} density", low=0.0, low_open=True))


@dataclass(frozen=True)
class PairProperties:
    """Friction and restitution of a material pair.

    Parameters
    ----------
    friction : float
        Coulomb friction coefficient (>= 0).
    restitution : float
        Normal coefficient of restitution, in [0, 1].
    """

    friction: float
    restitution: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", check_real(self.friction, "friction", low=0.0))
        object.__setattr__(self, "restitution",
                           check_real(self.restitution, "restitution", low=0.0, high=1.0))


@dataclass(frozen=True)
class PlaneWall:
    """An infinite plane; bodies live on the side its ``normal`` points to."""

    name: str
    material: str
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        check_name(self.name, "wall name")
        check_name(self.material, f"wall {self.name!r}: material")
        object.__setattr__(self, "point", check_vector(self.point, f"wall {self.name!r}: point"))
        n = np.array(check_vector(self.normal, f"wall {self.name!r}: normal"))
        length = float(np.linalg.norm(n))
        if length == 0.0:
            raise ConfigError(f"wall {self.name!r}: normal must not be the zero vector")
        object.__setattr__(self, "normal", tuple(float(x) for x in n / length))

    def signed_distance(self, positions: np.ndarray) -> np.ndarray:
        """Distance of points from the plane, positive on the bodies' side."""
        return (np.asarray(positions) - np.array(self.point)) @ np.array(self.normal)


@dataclass(frozen=True)
class CylinderWall:
    """The inner surface of an infinite cylinder about a vertical (z) axis; bodies live inside."""

    name: str
    material: str
    radius: float
    center: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        check_name(self.name, "wall name")
        check_name(self.material, f"wall {self.name!r}: material")
        object.__setattr__(self, "radius",
                           check_real(self.radius, f"wall {self.name!r}: radius", low=0.0, low_open=True))
        object.__setattr__(self, "center", check_vector(self.center, f"wall {self.name!r}: center", 2))

    def signed_distance(self, positions: np.ndarray) -> np.ndarray:
        """Distance of points from the cylinder surface, positive inside."""
        p = np.asarray(positions)
        rho = np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1])
        return self.radius - rho


Wall = PlaneWall | CylinderWall


@dataclass(frozen=True)
class ExternalForce:
    """A force on a named body: ``F(t) = constant + rate * max(t - start_time, 0)`` (N, N/s)."""

    body: str
    constant: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_time: float = 0.0

    def __post_init__(self) -> None:
        check_name(self.body, "external force: body")
        object.__setattr__(self, "constant", check_vector(self.constant, f"external force on {self.body!r}: constant"))
        object.__setattr__(self, "rate", check_vector(self.rate, f"external force on {self.body!r}: rate"))
        object.__setattr__(self, "start_time",
                           check_real(self.start_time, f"external force on {self.body!r}: start_time"))

    def at(self, time: float) -> np.ndarray:
        """The force vector at ``time``."""
        return np.array(self.constant) + np.array(self.rate) * max(time - self.start_time, 0.0)


@dataclass(frozen=True)
class Sphere:
    """One spherical body, for building scenes by hand (see :class:`Bodies` for many at once)."""

    position: tuple[float, float, float]
    radius: float
    material: str
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: str = "bead"
    name: str | None = None


@dataclass(frozen=True, eq=False)
class Bodies:
    """Spherical bodies as arrays (struct of arrays).

    Attributes
    ----------
    positions, velocities, angular_velocities : ndarray, shape (N, 3)
    radii : ndarray, shape (N,)
    materials : tuple of str, length N
        Material name of each body (stored as a tuple so that it is immutable).
    kinds : ndarray of int8, shape (N,)
    names : dict of str to int
    """

    positions: np.ndarray
    radii: np.ndarray
    materials: tuple[str, ...]
    velocities: np.ndarray
    angular_velocities: np.ndarray
    kinds: np.ndarray
    names: Mapping[str, int] = field(default_factory=dict)

    @classmethod
    def empty(cls) -> "Bodies":
        """No bodies."""
        return cls(np.zeros((0, 3)), np.zeros(0), (), np.zeros((0, 3)), np.zeros((0, 3)),
                   np.zeros(0, np.int8), {})

    @classmethod
    def from_spheres(cls, spheres: Iterable[Sphere]) -> "Bodies":
        """Collect single :class:`Sphere` objects into arrays."""
        spheres = list(spheres)
        if not spheres:
            return cls.empty()
        names: dict[str, int] = {}
        for k, s in enumerate(spheres):
            if s.name is not None:
                check_name(s.name, f"body {k} name")
                if s.name in names:
                    raise ConfigError(f"body name {s.name!r} is used twice (bodies {names[s.name]} and {k})")
                names[s.name] = k
        kinds = []
        for k, s in enumerate(spheres):
            try:
                kinds.append(kind_code(s.kind))
            except ValueError as exc:
                raise ConfigError(f"body {k}: {exc}") from None
        return cls(
            positions=_array([check_vector(s.position, f"body {k} position") for k, s in enumerate(spheres)], (-1, 3)),
            radii=np.array([check_real(s.radius, f"body {k} radius", low=0.0, low_open=True)
                            for k, s in enumerate(spheres)], dtype=float),
            materials=tuple(s.material for s in spheres),
            velocities=_array([check_vector(s.velocity, f"body {k} velocity") for k, s in enumerate(spheres)], (-1, 3)),
            angular_velocities=_array([check_vector(s.angular_velocity, f"body {k} angular_velocity")
                                       for k, s in enumerate(spheres)], (-1, 3)),
            kinds=np.array(kinds, dtype=np.int8),
            names=names,
        )

    def __len__(self) -> int:
        return int(self.radii.shape[0])

    def concat(self, other: "Bodies") -> "Bodies":
        """These bodies followed by ``other`` (its names are shifted)."""
        n = len(self)
        clash = set(self.names) & set(other.names)
        if clash:
            raise ConfigError(f"body names used twice: {sorted(clash)}")
        names = dict(self.names)
        names.update({k: v + n for k, v in other.names.items()})
        return Bodies(np.vstack([self.positions, other.positions]), np.concatenate([self.radii, other.radii]),
                      self.materials + other.materials, np.vstack([self.velocities, other.velocities]),
                      np.vstack([self.angular_velocities, other.angular_velocities]),
                      np.concatenate([self.kinds, other.kinds]).astype(np.int8), names)


def _array(rows: list, shape: tuple[int, int]) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(shape)


def _pair_key(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


_SCENE_KEYS = {"name", "gravity", "materials", "pairs", "walls", "bodies", "external_forces"}


class Scene:
    """Everything that exists in a simulation, validated on construction.

    Parameters
    ----------
    materials : sequence of Material
    pairs : mapping of (str, str) to PairProperties
        Friction and restitution per unordered material pair. Every pair of materials that can
        touch (body-body, body-wall) must be defined.
    bodies : Bodies or sequence of Sphere
    walls : sequence of PlaneWall or CylinderWall
    gravity : 3 floats, m/s^2
    external_forces : sequence of ExternalForce
    name : str
        Free-form label.

    Raises
    ------
    ConfigError
        For any inconsistency: unknown material, undefined pair, non-finite value, coincident
        body centres, a body outside a wall, duplicate names.
    """

    def __init__(self, *, materials: Sequence[Material], pairs: Mapping[tuple[str, str], PairProperties],
                 bodies: Bodies | Sequence[Sphere] = (), walls: Sequence[Wall] = (),
                 gravity: Sequence[float] = (0.0, 0.0, -9.81),
                 external_forces: Sequence[ExternalForce] = (), name: str = "") -> None:
        self.name = str(name)
        self.materials: dict[str, Material] = {}
        for m in materials:
            if not isinstance(m, Material):
                raise ConfigError(f"materials must be Material objects, got {m!r}")
            if m.name in self.materials:
                raise ConfigError(f"material {m.name!r} is defined twice")
            self.materials[m.name] = m
        self.pairs: dict[tuple[str, str], PairProperties] = {}
        for key, props in dict(pairs).items():
            a, b = key
            for mat in (a, b):
                if mat not in self.materials:
                    raise ConfigError(f"pair ({a}, {b}) names material {mat!r}, which is not defined; "
                                      f"materials: {sorted(self.materials)}")
            if not isinstance(props, PairProperties):
                raise ConfigError(f"pair ({a}, {b}) must be PairProperties, got {props!r}")
            k = _pair_key(a, b)
            if k in self.pairs and self.pairs[k] != props:
                raise ConfigError(f"pair ({a}, {b}) is defined twice with different values")
            self.pairs[k] = props
        self.bodies = bodies if isinstance(bodies, Bodies) else Bodies.from_spheres(bodies)
        self.walls: tuple[Wall, ...] = tuple(walls)
        self.gravity = check_vector(gravity, "gravity")
        self.external_forces: tuple[ExternalForce, ...] = tuple(external_forces)
        self._validate()

    # ----------------------------------------------------------------------------------- checks
    def _validate(self) -> None:
        b = self.bodies
        n = len(b)
        if b.positions.shape != (n, 3) or b.velocities.shape != (n, 3) or b.angular_velocities.shape != (n, 3) \
                or len(b.materials) != n or b.kinds.shape != (n,):
            raise ConfigError("bodies: arrays of inconsistent length")
        for arr, what in () if n == 0 else ((b.positions, "position"), (b.velocities, "velocity"),
                          (b.angular_velocities, "angular_velocity"), (b.radii, "radius")):
            bad = np.flatnonzero(~np.isfinite(arr).reshape(n, -1).all(axis=1))
            if bad.size:
                raise ConfigError(f"body {bad[0]}: {what} {arr[bad[0]]!r} is not finite")
        bad = np.flatnonzero(b.radii <= 0)
        if bad.size:
            raise ConfigError(f"body {bad[0]}: radius {b.radii[bad[0]]!r} must be > 0")
        bad = np.flatnonzero((b.kinds < 0) | (b.kinds >= len(KIND_NAMES)))
        if bad.size:
            raise ConfigError(f"body {bad[0]}: kind code {b.kinds[bad[0]]} unknown; allowed 0..{len(KIND_NAMES) - 1}")
        for name, idx in b.names.items():
            check_name(name, "body name")
            if not 0 <= idx < n:
                raise ConfigError(f"body name {name!r} points at index {idx}, outside 0..{n - 1}")
        for k, mat in enumerate(b.materials):
            if mat not in self.materials:
                raise ConfigError(f"body {k}: material {mat!r} is not defined; materials: {sorted(self.materials)}")
        wall_names = [w.name for w in self.walls]
        for w in self.walls:
            if not isinstance(w, (PlaneWall, CylinderWall)):
                raise ConfigError(f"walls must be PlaneWall or CylinderWall, got {w!r}")
            if wall_names.count(w.name) > 1:
                raise ConfigError(f"wall name {w.name!r} is used twice")
            if w.material not in self.materials:
                raise ConfigError(f"wall {w.name!r}: material {w.material!r} is not defined; "
                                  f"materials: {sorted(self.materials)}")
        # Every pair that can touch must be defined.
        body_mats = sorted(set(b.materials))
        needed = {_pair_key(x, y): "two bodies" for i, x in enumerate(body_mats) for y in body_mats[i:]}
        for w in self.walls:
            for x in body_mats:
                needed.setdefault(_pair_key(x, w.material), f"a body and wall {w.name!r}")
        for key, why in needed.items():
            if key not in self.pairs:
                raise ConfigError(f"material pair ({key[0]}, {key[1]}) is needed (contact between {why}) "
                                  "but has no friction/restitution defined")
        for f in self.external_forces:
            if f.body not in b.names:
                raise ConfigError(f"external force on body {f.body!r}: no body has that name; "
                                  f"named bodies: {sorted(b.names)}")
        # Bodies outside a wall.
        for w in self.walls:
            if n == 0:
                break
            dist = w.signed_distance(b.positions)
            bad = np.flatnonzero(dist < 0.0)
            if bad.size:
                k = int(bad[0])
                raise ConfigError(f"body {k} at {tuple(b.positions[k])} is outside wall {w.name!r} "
                                  f"(its centre is {-dist[k]:.6g} m beyond it)")
        # Coincident centres have no contact normal.
        if n > 1:
            from scipy.spatial import cKDTree

            tol = 1e-9 * float(b.radii.max())
            close = cKDTree(b.positions).query_pairs(tol, output_type="ndarray")
            if len(close):
                i, j = (int(x) for x in close[0])
                raise ConfigError(f"bodies {i} and {j} have coincident centres at {tuple(b.positions[i])}: "
                                  "a contact between them has no normal direction")

    # ------------------------------------------------------------------------------- properties
    def pair(self, a: str, b: str) -> PairProperties:
        """Properties of the material pair ``(a, b)`` (order does not matter)."""
        try:
            return self.pairs[_pair_key(a, b)]
        except KeyError:
            raise ConfigError(f"material pair ({a}, {b}) is not defined") from None

    @property
    def n_bodies(self) -> int:
        """Number of bodies."""
        return len(self.bodies)

    def masses(self) -> np.ndarray:
        """Mass of each body from its radius and material density."""
        dens = np.array([self.materials[m].density for m in self.bodies.materials])
        return dens * 4.0 / 3.0 * np.pi * self.bodies.radii ** 3

    def body_mass(self, name: str) -> float:
        """Mass of a named body."""
        idx = self.index_of(name)
        return sphere_mass(float(self.bodies.radii[idx]), self.materials[self.bodies.materials[idx]].density)

    def index_of(self, name: str) -> int:
        """Index of a named body."""
        try:
            return int(self.bodies.names[name])
        except KeyError:
            raise ConfigError(f"no body named {name!r}; named bodies: {sorted(self.bodies.names)}") from None

    @property
    def has_friction(self) -> bool:
        """True if any pair that can touch has a non-zero friction coefficient."""
        return any(p.friction > 0.0 for p in self.pairs.values())

    @property
    def has_gravity(self) -> bool:
        """True if gravity is non-zero."""
        return any(g != 0.0 for g in self.gravity)

    def describe(self) -> str:
        """A short human-readable account of what the scene contains."""
        counts = {name: int(np.sum(self.bodies.kinds == code)) for code, name in enumerate(KIND_NAMES)}
        parts = [f"{v} {k}{'s' if v != 1 else ''}" for k, v in counts.items() if v]
        walls = ", ".join(f"{type(w).__name__}({w.name})" for w in self.walls) or "no walls"
        fric = "with friction" if self.has_friction else "frictionless"
        grav = f"gravity {self.gravity}" if self.has_gravity else "no gravity"
        return f"scene {self.name!r}: {', '.join(parts) or 'no bodies'}; {walls}; {fric}; {grav}"

    # ---------------------------------------------------------------------------- derivations
    def replace(self, **changes: Any) -> "Scene":
        """A new scene with some constructor arguments replaced (validated again)."""
        args = dict(materials=list(self.materials.values()), pairs=dict(self.pairs), bodies=self.bodies,
                    walls=self.walls, gravity=self.gravity, external_forces=self.external_forces, name=self.name)
        args.update(changes)
        return Scene(**args)

    def with_bodies(self, bodies: Bodies) -> "Scene":
        """A new scene with these bodies appended to the existing ones."""
        return self.replace(bodies=self.bodies.concat(bodies))

    def scaled_stiffness(self, factor: float) -> "Scene":
        """A new scene with every Young's modulus multiplied by ``factor`` (softening when < 1)."""
        check_real(factor, "stiffness factor", low=0.0, low_open=True)
        mats = [replace(m, youngs_modulus=m.youngs_modulus * factor) for m in self.materials.values()]
        return self.replace(materials=mats)

    # ------------------------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (the TOML layout)."""
        b = self.bodies
        inv_names = {v: k for k, v in b.names.items()}
        bodies = []
        for k in range(len(b)):
            row: dict[str, Any] = {"position": b.positions[k].tolist(), "radius": float(b.radii[k]),
                                   "material": b.materials[k], "kind": KIND_NAMES[int(b.kinds[k])]}
            if np.any(b.velocities[k]):
                row["velocity"] = b.velocities[k].tolist()
            if np.any(b.angular_velocities[k]):
                row["angular_velocity"] = b.angular_velocities[k].tolist()
            if k in inv_names:
                row["name"] = inv_names[k]
            bodies.append(row)
        walls = []
        for w in self.walls:
            if isinstance(w, PlaneWall):
                walls.append({"type": "plane", "name": w.name, "material": w.material,
                              "point": list(w.point), "normal": list(w.normal)})
            else:
                walls.append({"type": "cylinder", "name": w.name, "material": w.material,
                              "radius": w.radius, "center": list(w.center)})
        return {
            "name": self.name,
            "gravity": list(self.gravity),
            "materials": [{"name": m.name, "youngs_modulus": m.youngs_modulus, "poisson_ratio": m.poisson_ratio,
                           "density": m.density} for m in self.materials.values()],
            "pairs": [{"materials": list(k), "friction": p.friction, "restitution": p.restitution}
                      for k, p in self.pairs.items()],
            "walls": walls,
            "bodies": bodies,
            "external_forces": [{"body": f.body, "constant": list(f.constant), "rate": list(f.rate),
                                 "start_time": f.start_time} for f in self.external_forces],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Scene":
        """Build a scene from its plain-data form; unknown keys raise ConfigError naming them."""
        _no_unknown(data, _SCENE_KEYS, "scene")
        mats = [_build(Material, row, f"materials[{k}]", {"name", "youngs_modulus", "poisson_ratio", "density"})
                for k, row in enumerate(_list(data, "materials"))]
        pairs: dict[tuple[str, str], PairProperties] = {}
        for k, row in enumerate(_list(data, "pairs")):
            _no_unknown(row, {"materials", "friction", "restitution"}, f"pairs[{k}]")
            names = row.get("materials")
            if not isinstance(names, list) or len(names) != 2 or not all(isinstance(x, str) for x in names):
                raise ConfigError(f"pairs[{k}].materials must be a list of two material names, got {names!r}")
            _require(row, ("friction", "restitution"), f"pairs[{k}]")
            try:
                pairs[(names[0], names[1])] = PairProperties(row["friction"], row["restitution"])
            except ConfigError as exc:
                raise ConfigError(f"pairs[{k}] ({names[0]}, {names[1]}): {exc}") from None
        walls: list[Wall] = []
        for k, row in enumerate(_list(data, "walls")):
            kind = row.get("type")
            fields_ = {"type", "name", "material"}
            if kind == "plane":
                walls.append(_build(PlaneWall, row, f"walls[{k}]", fields_ | {"point", "normal"}, skip={"type"}))
            elif kind == "cylinder":
                walls.append(_build(CylinderWall, row, f"walls[{k}]", fields_ | {"radius", "center"}, skip={"type"}))
            else:
                raise ConfigError(f"walls[{k}].type is {kind!r}; allowed: 'plane', 'cylinder'")
        spheres = [_build(Sphere, row, f"bodies[{k}]", {"position", "radius", "material", "velocity",
                                                         "angular_velocity", "kind", "name"})
                   for k, row in enumerate(_list(data, "bodies"))]
        forces = [_build(ExternalForce, row, f"external_forces[{k}]", {"body", "constant", "rate", "start_time"})
                  for k, row in enumerate(_list(data, "external_forces"))]
        return cls(materials=mats, pairs=pairs, bodies=spheres, walls=walls,
                   gravity=data.get("gravity", (0.0, 0.0, -9.81)), external_forces=forces,
                   name=data.get("name", ""))

    @classmethod
    def from_toml(cls, path: str | Path) -> "Scene":
        """Load a scene from a TOML file (see ``docs/scene.md`` for the layout)."""
        from ._toml import read_toml

        return cls.from_dict(read_toml(path, "scene file"))

    def to_toml(self, path: str | Path | None = None) -> str:
        """Write the scene as TOML (to ``path`` if given) and return the text."""
        import tomli_w

        text = tomli_w.dumps(self.to_dict())
        if path is not None:
            Path(path).write_text(text)
        return text


def _list(data: Mapping[str, Any], key: str) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise ConfigError(f"{key} must be a list of tables, got {type(value).__name__}")
    for k, row in enumerate(value):
        if not isinstance(row, Mapping):
            raise ConfigError(f"{key}[{k}] must be a table, got {row!r}")
    return value


def _no_unknown(row: Mapping[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(row) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed keys: {', '.join(sorted(allowed))}")


def _require(row: Mapping[str, Any], keys: Iterable[str], where: str) -> None:
    for key in keys:
        if key not in row:
            raise ConfigError(f"{where}: missing key {key!r}")


def _build(cls: type, row: Mapping[str, Any], where: str, allowed: set[str], skip: set[str] = frozenset()):
    _no_unknown(row, allowed, where)
    args = {k: v for k, v in row.items() if k not in skip}
    try:
        return cls(**args)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
