"""Shared fixtures: ``backend`` runs a test once per available simulator backend."""

from __future__ import annotations

import shutil

import pytest

import granfail


def _backend_params():
    params = []
    for name in ("numba", "liggghts"):
        marks = []
        if name == "liggghts":
            marks.append(pytest.mark.liggghts)
            if shutil.which("liggghts") is None:
                marks.append(pytest.mark.skip(reason="LIGGGHTS binary 'liggghts' not on PATH"))
        if name not in granfail.available_backends():
            marks.append(pytest.mark.skip(reason=f"backend {name!r} is not installed"))
        params.append(pytest.param(name, marks=marks, id=name))
    return params


@pytest.fixture(params=_backend_params())
def backend(request) -> str:
    """Name of a simulator backend; tests using it run once per available backend."""
    return request.param
