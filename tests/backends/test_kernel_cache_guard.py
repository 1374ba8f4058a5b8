"""The Numba cache of the kernels is dropped when any kernel source changes (Numba checks only the caller's file)."""

from __future__ import annotations

from granfail.backends.numba._cache_guard import STAMP_NAME, clear_stale_cache, sources_digest


def _package(tmp_path):
    for name in ("a", "b"):
        (tmp_path / f"{name}.py").write_text(f"X = '{name}'\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    return cache


def test_an_edit_of_any_kernel_module_drops_the_cache(tmp_path):
    cache = _package(tmp_path)
    mods = ("a", "b")
    (cache / "a.f-1.py311.nbi").write_text("index")
    (cache / "a.f-1.py311.1.nbc").write_text("code")
    (cache / "a.cpython-311.pyc").write_text("bytecode")
    assert clear_stale_cache(tmp_path, mods)  # no stamp yet: whatever is there may be stale
    assert not list(cache.glob("*.nb?")) and (cache / "a.cpython-311.pyc").exists()
    assert (cache / STAMP_NAME).read_text().strip() == sources_digest(tmp_path, mods)
    (cache / "a.f-1.py311.nbi").write_text("index")  # compiled again from these sources
    assert not clear_stale_cache(tmp_path, mods)  # unchanged sources: the cache stays
    assert (cache / "a.f-1.py311.nbi").exists()
    (tmp_path / "b.py").write_text("X = 'edited'\n")  # an inlined callee's module changes
    assert clear_stale_cache(tmp_path, mods)
    assert not (cache / "a.f-1.py311.nbi").exists()


def test_an_unreadable_package_is_left_alone(tmp_path):
    assert clear_stale_cache(tmp_path / "missing", ("a",)) is False
