"""State mappings the LIGGGHTS backend reads: its own, generic ones, and the Numba backend's.

A LIGGGHTS state (``format == STATE_FORMAT``) holds a ``write_restart`` file and the bodies as
arrays. A generic state is any mapping with ``positions``, ``velocities``,
``angular_velocities``, ``radii``, ``materials`` (names), ``kinds`` and optionally ``names``
(or ``name_keys``/``name_values``), ``time`` and ``step``. A Numba backend state (its own array
names) is translated to the generic form; its contact histories are not carried over, since
LIGGGHTS has no command that sets them.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ...errors import ConfigError
from ...scene import Bodies, ExternalForce

STATE_FORMAT = "granfail-liggghts-1"


def _from_numba(state: Mapping[str, Any]) -> dict[str, Any]:
    """The generic form of a Numba backend state (x, v, w, rad, mat indices, kind, external)."""
    materials = list(state["materials"])
    out: dict[str, Any] = {
        "positions": state["x"], "velocities": state["v"], "angular_velocities": state["w"],
        "radii": state["rad"], "materials": [materials[int(k)] for k in np.asarray(state["mat"])],
        "kinds": state["kind"], "names": dict(state.get("names", {})), "step": int(state.get("step", 0)),
        "time": int(state.get("step", 0)) * float(state.get("dt", 0.0)),
    }
    external = dict(state.get("external", {}))
    out["force_bodies"] = list(external)
    out["force_constant"] = [list(c) for c, _, _ in external.values()]
    out["force_rate"] = [list(r) for _, r, _ in external.values()]
    out["force_start"] = [float(t) for _, _, t in external.values()]
    return out


def bodies_from_state(state: Mapping[str, Any]) -> tuple[Bodies, list[ExternalForce], float, int]:
    """Bodies, external forces, time and step of a state mapping (see the module docstring).

    Raises
    ------
    ConfigError
        If keys are missing (the message lists them).
    """
    if state.get("backend") == "numba" and "x" in state:
        state = _from_numba(state)
    need = ("positions", "velocities", "angular_velocities", "radii", "materials", "kinds")
    missing = [k for k in need if k not in state]
    if missing:
        raise ConfigError(f"state lacks {', '.join(repr(m) for m in missing)}; it needs {', '.join(need)}")
    names: dict[str, int] = {}
    if "name_keys" in state:
        names = {str(k): int(v) for k, v in zip(state["name_keys"], state["name_values"])}
    elif "names" in state and isinstance(state["names"], Mapping):
        names = {str(k): int(v) for k, v in state["names"].items()}
    bodies = Bodies(np.array(state["positions"], float).reshape(-1, 3), np.array(state["radii"], float).ravel(),
                    tuple(str(m) for m in state["materials"]), np.array(state["velocities"], float).reshape(-1, 3),
                    np.array(state["angular_velocities"], float).reshape(-1, 3),
                    np.array(state["kinds"], np.int8).ravel(), names)
    forces = []
    if "force_bodies" in state:
        for k, body in enumerate(state["force_bodies"]):
            forces.append(ExternalForce(str(body), tuple(state["force_constant"][k]), tuple(state["force_rate"][k]),
                                        float(state["force_start"][k])))
    return bodies, forces, float(state.get("time", 0.0)), int(state.get("step", 0))
