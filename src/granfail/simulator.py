"""The :class:`Simulator` interface and the backend registry.

Every backend is a subclass of :class:`Simulator` registered under a name. Code above the
backends (protocol, measures, analysis) is written against this interface only.

>>> from granfail import Simulator, scenes
>>> sim = Simulator.create("numba", scenes.two_spheres_demo(), dt=1e-6)  # doctest: +SKIP
"""

from __future__ import annotations

import abc
import importlib
import importlib.util
import math
import warnings
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Callable, ClassVar, Mapping

import numpy as np

from .errors import BackendNotAvailableError, ConfigError, StabilityError
from .physics import effective_radius, effective_youngs_modulus, hertz_contact_time, rayleigh_time_step
from .scene import Bodies, ExternalForce, Scene, check_real
from .snapshot import Snapshot

_STABILITY_POLICIES = ("error", "warn")
#: Allowed values of :attr:`SimulatorOptions.tangential_cap`.
TANGENTIAL_CAPS = ("spring", "total")


@dataclass(frozen=True)
class SimulatorOptions:
    """Numerical options of a simulation (validated on construction).

    Parameters
    ----------
    dt : float
        Time step in s (the reference study uses 5e-7 s).
    skin : float or None
        Verlet-list skin distance in m; ``None``: the backend's choice (Numba: tuned at run time
        between 0.05 and 0.2 x the smallest body radius from the measured cost of rebuilds and
        listed pairs, see docs/engine.md; LIGGGHTS: 0.2 x the smallest radius). The Numba
        backend's results do not depend on it.
    threads : int or None
        Worker threads (Numba) or MPI ranks (LIGGGHTS); ``None`` = backend default.
    stability : {"error", "warn"}
        What to do when ``dt`` exceeds the stable limit (see :meth:`Simulator.stability_report`).
    max_rayleigh_fraction : float
        Largest allowed ``dt / t_Rayleigh``.
    min_steps_per_contact : float
        Smallest allowed ``t_contact / dt`` for an impact at ``impact_velocity``.
    impact_velocity : float or None
        Largest expected impact speed in m/s for the Hertz contact time; ``None`` means
        ``sqrt(2 |g| h)`` with ``h`` the height span of the scene's bodies (at least 0.1 m/s).
    max_overlap_fraction : float
        A contact overlap above this fraction of the smaller radius is a numerical blow-up.
    chunk_steps : int
        Steps taken inside compiled code between returns to Python.
    tangential_cap : {"spring", "total"}
        What the Coulomb limit ``mu |F_n|`` caps. ``"spring"`` (SPEC, LIGGGHTS): the spring force
        ``k_t |xi|`` is tested and, while a contact sticks, the tangential damping is added on
        top without a cap. ``"total"``: spring plus damping is tested and capped; on sliding the
        spring is set to carry the capped force, ``k_t xi = -F_t`` (docs/engine.md). Numba only.
    limit_damping : bool
        If true, the damped normal force never turns attractive (``F_n = max(F_n, 0)``, as
        LAMMPS's granular ``limit_damping``); a separating contact then has no friction either.
        Numba only.
    thread_fallback : bool
        Numba with more than one thread: time the chunks of steps and run them on one thread
        while that is faster (a busy machine, where spinning threads wait for each other),
        probing the asked count now and then. Results do not depend on it (they are the same
        for any thread count). Turn it off to time a fixed thread count.
    thread_balance : bool
        Numba with more than one thread: count the cycles each thread spends on its share of a
        step and move the split of the bodies between threads until they finish together. Off
        by default: on the shared development host it gained nothing over the even split in
        5,900 paired rounds over two 25-minute runs (docs/engine.md); turn it on where one core is slower than the
        other for long stretches and in proportion to its work (a processor with fast and slow
        cores). Results do not depend on it (they are the same for any split).
    """

    dt: float = 5e-7
    skin: float | None = None
    threads: int | None = None
    stability: str = "error"
    max_rayleigh_fraction: float = 0.3
    min_steps_per_contact: float = 20.0
    impact_velocity: float | None = None
    max_overlap_fraction: float = 0.25
    chunk_steps: int = 1000
    tangential_cap: str = "spring"
    limit_damping: bool = False
    thread_fallback: bool = True
    thread_balance: bool = False

    def __post_init__(self) -> None:
        check_real(self.dt, "dt", low=0.0, low_open=True)
        if self.skin is not None:
            check_real(self.skin, "skin", low=0.0, low_open=True)
        if self.threads is not None and (not isinstance(self.threads, int) or isinstance(self.threads, bool)
                                         or self.threads < 1):
            raise ConfigError(f"threads = {self.threads!r} must be a positive integer or None")
        if self.stability not in _STABILITY_POLICIES:
            raise ConfigError(f"stability = {self.stability!r}; allowed: {', '.join(_STABILITY_POLICIES)}")
        check_real(self.max_rayleigh_fraction, "max_rayleigh_fraction", low=0.0, low_open=True)
        check_real(self.min_steps_per_contact, "min_steps_per_contact", low=0.0)
        if self.impact_velocity is not None:
            check_real(self.impact_velocity, "impact_velocity", low=0.0, low_open=True)
        check_real(self.max_overlap_fraction, "max_overlap_fraction", low=0.0, high=1.0, low_open=True)
        if not isinstance(self.chunk_steps, int) or isinstance(self.chunk_steps, bool) or self.chunk_steps < 1:
            raise ConfigError(f"chunk_steps = {self.chunk_steps!r} must be a positive integer")
        if self.tangential_cap not in TANGENTIAL_CAPS:
            raise ConfigError(f"tangential_cap = {self.tangential_cap!r}; allowed: "
                              + ", ".join(repr(c) for c in TANGENTIAL_CAPS))
        if not isinstance(self.limit_damping, (bool, np.bool_)):
            raise ConfigError(f"limit_damping = {self.limit_damping!r} must be True or False")
        object.__setattr__(self, "limit_damping", bool(self.limit_damping))
        if not isinstance(self.thread_fallback, (bool, np.bool_)):
            raise ConfigError(f"thread_fallback = {self.thread_fallback!r} must be True or False")
        object.__setattr__(self, "thread_fallback", bool(self.thread_fallback))
        if not isinstance(self.thread_balance, (bool, np.bool_)):
            raise ConfigError(f"thread_balance = {self.thread_balance!r} must be True or False")
        object.__setattr__(self, "thread_balance", bool(self.thread_balance))

    @property
    def spec_contact_law(self) -> bool:
        """True when neither contact-law option departs from SPEC section 2 (the LIGGGHTS law)."""
        return self.tangential_cap == "spring" and not self.limit_damping

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "SimulatorOptions":
        """Build from a mapping; unknown keys raise ConfigError naming them."""
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigError(f"unknown simulator option {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")
        return cls(**dict(data))

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return asdict(self)

    def replace(self, **changes: Any) -> "SimulatorOptions":
        """A copy with some options changed (validated again)."""
        return replace(self, **changes)


@dataclass(frozen=True)
class StabilityReport:
    """Time-step stability estimates of a scene (SI units).

    Attributes
    ----------
    dt : float
        The time step in use.
    rayleigh_time_step : float
        Smallest Rayleigh time step over the bodies' materials and sizes.
    rayleigh_fraction : float
        ``dt / rayleigh_time_step``.
    impact_velocity : float
        Impact speed used for the Hertz time.
    hertz_contact_time : float
        Shortest undamped Hertz contact duration at that speed over the possible contact pairs.
    steps_per_contact : float
        ``hertz_contact_time / dt``.
    """

    dt: float
    rayleigh_time_step: float
    rayleigh_fraction: float
    impact_velocity: float
    hertz_contact_time: float
    steps_per_contact: float

    def problems(self, options: SimulatorOptions) -> list[str]:
        """Human-readable reasons why ``dt`` is above the limits set in ``options`` (empty if fine)."""
        out = []
        if self.rayleigh_fraction > options.max_rayleigh_fraction:
            out.append(f"dt = {self.dt:.3g} s is {self.rayleigh_fraction:.3g} x the Rayleigh time step "
                       f"{self.rayleigh_time_step:.3g} s (allowed: at most {options.max_rayleigh_fraction:g} x)")
        if self.steps_per_contact < options.min_steps_per_contact:
            out.append(f"dt = {self.dt:.3g} s resolves a Hertz contact of {self.hertz_contact_time:.3g} s "
                       f"(impact at {self.impact_velocity:.3g} m/s) in only {self.steps_per_contact:.3g} steps "
                       f"(required: at least {options.min_steps_per_contact:g})")
        return out


def check_start_overlaps(scene: Scene, max_fraction: float) -> None:
    """Refuse a scene whose bodies already overlap each other or a wall by more than
    ``max_fraction`` of the (smaller) radius: the first step would push them apart at a speed
    the time step cannot follow, and the run would stop blaming the time step."""
    b = scene.bodies
    n = len(b)
    if n == 0:
        return
    for w in scene.walls:
        depth = b.radii - w.signed_distance(b.positions)
        frac = depth / b.radii
        k = int(np.argmax(frac))
        if frac[k] > max_fraction:
            raise ConfigError(f"body {k} at {tuple(float(x) for x in b.positions[k])} reaches {depth[k]:.3g} m "
                              f"({frac[k]:.2g} of its radius) into wall {w.name!r} at the start; allowed: at most "
                              f"{max_fraction:g} (SimulatorOptions.max_overlap_fraction). Move it out")
    if n > 1:
        from scipy.spatial import cKDTree

        pairs = cKDTree(b.positions).query_pairs(2.0 * float(b.radii.max()), output_type="ndarray")
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            gap = np.linalg.norm(b.positions[i] - b.positions[j], axis=1) - b.radii[i] - b.radii[j]
            frac = -gap / np.minimum(b.radii[i], b.radii[j])
            k = int(np.argmax(frac))
            if frac[k] > max_fraction:
                raise ConfigError(f"bodies {int(i[k])} and {int(j[k])} overlap by {-gap[k]:.3g} m ({frac[k]:.2g} of "
                                  f"the smaller radius) at the start; allowed: at most {max_fraction:g} "
                                  "(SimulatorOptions.max_overlap_fraction). Move them apart")


def body_indices(indices: Any, n_bodies: int) -> np.ndarray:
    """Sorted unique body indices from ``indices``; ConfigError for non-integers or indices out of range."""
    arr = np.asarray(indices)
    if arr.size == 0:
        return np.zeros(0, np.int64)
    if arr.dtype.kind not in "iu":
        raise ConfigError(f"body indices must be integers, got {arr.ravel()[:3].tolist()} (dtype {arr.dtype})")
    idx = np.unique(arr.astype(np.int64).ravel())
    if idx[0] < 0 or idx[-1] >= n_bodies:
        raise ConfigError(f"body index {int(idx[0] if idx[0] < 0 else idx[-1])} is outside 0..{n_bodies - 1}")
    return idx


def stability_report(scene: Scene, options: SimulatorOptions) -> StabilityReport:
    """Rayleigh time step and Hertz contact time of ``scene`` under ``options`` (SPEC section 2)."""
    b = scene.bodies
    dt = options.dt
    if len(b) == 0:
        return StabilityReport(dt, math.inf, 0.0, 0.0, math.inf, math.inf)
    g = float(np.linalg.norm(scene.gravity))
    if options.impact_velocity is not None:
        speed = options.impact_velocity
    else:
        span = float(np.ptp(b.positions[:, 2])) + 2.0 * float(b.radii.max())
        speed = max(math.sqrt(2.0 * g * span), 0.1)
        speed = max(speed, float(np.linalg.norm(b.velocities, axis=1).max()) * 2.0)
    masses = scene.masses()
    t_r = math.inf
    t_c = math.inf
    # One representative body per (material, radius) class keeps this cheap for big scenes.
    classes: dict[tuple[str, float], float] = {}
    for mat, r, m in zip(b.materials, b.radii, masses):
        classes.setdefault((mat, float(r)), float(m))
    for (mat_name, r), m in classes.items():
        mat = scene.materials[mat_name]
        t_r = min(t_r, rayleigh_time_step(r, mat.density, mat.youngs_modulus, mat.poisson_ratio))
    items = list(classes.items())
    for a, ((ma, ra), mass_a) in enumerate(items):
        pa = scene.materials[ma]
        for (mb, rb), mass_b in items[a:]:
            pb = scene.materials[mb]
            y = effective_youngs_modulus(pa.youngs_modulus, pa.poisson_ratio, pb.youngs_modulus, pb.poisson_ratio)
            t_c = min(t_c, hertz_contact_time(y, effective_radius(ra, rb), mass_a * mass_b / (mass_a + mass_b), speed))
        for w in scene.walls:
            pw = scene.materials[w.material]
            y = effective_youngs_modulus(pa.youngs_modulus, pa.poisson_ratio, pw.youngs_modulus, pw.poisson_ratio)
            t_c = min(t_c, hertz_contact_time(y, ra, mass_a, speed))
    return StabilityReport(dt, t_r, dt / t_r, speed, t_c, t_c / dt)


class Simulator(abc.ABC):
    """A DEM simulation of a :class:`Scene`, advanced in time step by step.

    Create one with :meth:`Simulator.create`; backends subclass it and register a name with
    :func:`register_backend`. A simulator validates the scene and options before doing any work
    (see :meth:`check_stability`).
    """

    #: Registry name of the backend.
    backend_name: ClassVar[str] = ""

    def __init__(self, scene: Scene, options: SimulatorOptions) -> None:
        if not isinstance(scene, Scene):
            raise ConfigError(f"scene must be a granfail Scene, got {type(scene).__name__}")
        if not isinstance(options, SimulatorOptions):
            raise ConfigError(f"options must be SimulatorOptions, got {type(options).__name__}")
        self.options = options
        self.initial_scene = scene
        check_start_overlaps(scene, options.max_overlap_fraction)
        self.check_stability(scene, options)

    # ------------------------------------------------------------------------------- creation
    @staticmethod
    def create(backend: str, scene: Scene, options: SimulatorOptions | Mapping[str, Any] | None = None, *,
               backend_options: Mapping[str, Any] | None = None, **option_kwargs: Any) -> "Simulator":
        """Create a simulator of ``scene`` on the named backend.

        Parameters
        ----------
        backend : str
            A registered backend name (see :func:`available_backends`).
        scene : Scene
        options : SimulatorOptions or mapping, optional
        backend_options : mapping, optional
            Settings that only this backend understands, passed to its constructor as keyword
            arguments (e.g. ``{"config": {"binary": "/opt/liggghts", "ranks": 4}}`` for LIGGGHTS).
        **option_kwargs
            Individual options overriding those in ``options``.
        """
        cls = get_backend(backend)
        if options is None:
            opts = SimulatorOptions()
        elif isinstance(options, SimulatorOptions):
            opts = options
        else:
            opts = SimulatorOptions.from_mapping(options)
        if option_kwargs:
            allowed = {f.name for f in fields(SimulatorOptions)}
            unknown = sorted(set(option_kwargs) - allowed)
            if unknown:
                raise ConfigError(f"unknown simulator option {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")
            opts = opts.replace(**option_kwargs)
        extra = dict(backend_options or {})
        try:
            return cls(scene, opts, **extra)
        except TypeError as exc:
            if extra and "unexpected keyword" in str(exc):
                raise ConfigError(f"backend {backend!r} does not take the option(s) {sorted(extra)}: {exc}") from None
            raise

    @staticmethod
    def check_stability(scene: Scene, options: SimulatorOptions) -> StabilityReport:
        """Compare ``dt`` with the scene's stable limits; raise or warn as ``options.stability`` says."""
        report = stability_report(scene, options)
        problems = report.problems(options)
        if problems:
            message = "time step above the stable limit: " + "; ".join(problems)
            if options.stability == "error":
                raise StabilityError(message + " (set stability='warn' to run anyway)")
            warnings.warn(message, RuntimeWarning, stacklevel=3)
        return report

    def stability_report(self) -> StabilityReport:
        """Rayleigh time step and Hertz contact time of the current scene."""
        return stability_report(self.current_scene(), self.options)

    # -------------------------------------------------------------------------------- running
    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Simulated time in s."""

    @property
    @abc.abstractmethod
    def step_count(self) -> int:
        """Steps taken since creation (or since the restored state's origin)."""

    @property
    @abc.abstractmethod
    def n_bodies(self) -> int:
        """Number of bodies now in the simulation."""

    @abc.abstractmethod
    def step(self, n: int = 1) -> None:
        """Advance ``n`` time steps."""

    def run_until(self, time: float | None = None, *, condition: Callable[["Simulator"], bool] | None = None,
                  check_every: int = 1000, max_steps: int | None = None) -> bool:
        """Advance until a simulated time, a condition, or a step budget, whichever comes first.

        Parameters
        ----------
        time : float, optional
            Stop once the simulated time reaches this value (to within one step).
        condition : callable, optional
            ``condition(sim) -> bool``, checked every ``check_every`` steps; stop when true.
        check_every : int
            Steps between condition checks.
        max_steps : int, optional
            Stop after this many steps.

        Returns
        -------
        bool
            True if the condition became true, False otherwise.
        """
        if time is not None:
            if isinstance(time, bool) or not isinstance(time, (int, float, np.integer, np.floating)):
                raise ConfigError(f"run_until: time = {time!r} must be a number (s)")
            if math.isnan(time):
                raise ConfigError("run_until: time = nan; give a finite time in s (or math.inf with max_steps "
                                  "or a condition)")
            if math.isinf(time):
                if time < 0:
                    raise ConfigError("run_until: time = -inf; give a finite time in s")
                if condition is None and max_steps is None:
                    raise ConfigError("run_until: time = inf would never end; add max_steps or a condition")
                time = None  # no time limit
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer))
                                      or max_steps < 0):
            raise ConfigError(f"run_until: max_steps = {max_steps!r} must be a non-negative integer")
        if time is None and condition is None and max_steps is None:
            raise ConfigError("run_until needs a time, a condition or max_steps")
        if isinstance(check_every, bool) or not isinstance(check_every, int) or check_every < 1:
            raise ConfigError(f"check_every = {check_every!r} must be a positive integer")
        taken = 0
        while True:
            n = check_every
            if time is not None:
                remaining = int(round((time - self.time) / self.options.dt))
                if remaining <= 0:
                    return False
                n = min(n, remaining)
            if max_steps is not None:
                if taken >= max_steps:
                    return False
                n = min(n, max_steps - taken)
            self.step(n)
            taken += n
            if condition is not None and condition(self):
                return True

    @abc.abstractmethod
    def snapshot(self, contacts: bool = True) -> Snapshot:
        """The current state as a :class:`Snapshot` (``contacts=False`` skips the contact tables)."""

    @abc.abstractmethod
    def save_state(self) -> dict[str, Any]:
        """Full state (contact history included) as a dict of NumPy arrays and scalars."""

    @abc.abstractmethod
    def restore_state(self, state: Mapping[str, Any]) -> None:
        """Restore a state from :meth:`save_state`; the run then continues bit for bit (LIGGGHTS:
        as the saved run would after a set-up phase at that step)."""

    # --------------------------------------------------------------------- changing the scene
    @abc.abstractmethod
    def add_bodies(self, bodies: Bodies) -> np.ndarray:
        """Insert bodies (e.g. while pouring); returns their indices."""

    @abc.abstractmethod
    def remove_bodies(self, indices: np.ndarray) -> None:
        """Delete bodies; the remaining ones keep their order (indices shift down)."""

    @abc.abstractmethod
    def set_external_force(self, force: ExternalForce) -> None:
        """Set (replace) the external force on a named body."""

    @abc.abstractmethod
    def current_scene(self) -> Scene:
        """The scene as it is now (bodies at their current positions and velocities)."""

    def close(self) -> None:
        """Release resources (temporary files, external processes)."""

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


# ----------------------------------------------------------------------------------- registry
# name -> "module:Class" (imported lazily, so a backend's optional dependencies are only needed
# when it is used) or an already-imported class.
_REGISTRY: dict[str, str | type[Simulator]] = {
    "numba": "granfail.backends.numba:NumbaSimulator",
    "liggghts": "granfail.backends.liggghts:LiggghtsSimulator",
}


def register_backend(name: str, backend: str | type[Simulator]) -> None:
    """Register a backend class (or a ``"module:Class"`` path) under ``name``."""
    _REGISTRY[name] = backend


def get_backend(name: str) -> type[Simulator]:
    """The backend class registered under ``name``.

    Raises
    ------
    BackendNotAvailableError
        If the name is unknown (the message lists the known ones) or its module cannot be used.
    """
    if name not in _REGISTRY:
        raise BackendNotAvailableError(f"unknown backend {name!r}; available: {', '.join(available_backends())}")
    entry = _REGISTRY[name]
    if isinstance(entry, str):
        module_name, _, class_name = entry.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise BackendNotAvailableError(f"backend {name!r} cannot be loaded: {exc}") from exc
        entry = getattr(module, class_name)
        _REGISTRY[name] = entry
    return entry


def available_backends() -> list[str]:
    """Names of the registered backends whose modules can be imported."""
    names = []
    for name, entry in _REGISTRY.items():
        if isinstance(entry, str):
            spec = importlib.util.find_spec(entry.partition(":")[0])
            if spec is None:
                continue
        names.append(name)
    return names
