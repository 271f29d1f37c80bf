"""Compiled code is never stale: numba's cache is keyed on every source a function can see.

Each test works on a copy (tmp_path) and runs Python in subprocesses with PYTHONPATH at the
copy, so the shared caches of the working tree are not touched.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

HELPER = """
from numba import njit

@njit(cache=True)
def held():
    return 1.0
"""
CALLER = """
from numba import njit

from slipmj.helper import held

@njit(cache=True)
def twice():
    return 2.0 * held()
"""


def _run(code: str, path: Path, home: Path) -> str:
    env = {**os.environ, "PYTHONPATH": str(path), "XDG_CACHE_HOME": str(home)}
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=path, capture_output=True,
                         text=True, timeout=900, check=False)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def _mini_package(root: Path) -> Path:
    """A package named slipmj with the real cache module, a helper and a caller of it."""
    pkg = root / "slipmj"
    pkg.mkdir(parents=True)
    shutil.copy(ROOT / "slipmj" / "compiled_cache.py", pkg)
    (pkg / "__init__.py").write_text("from slipmj import compiled_cache  # noqa: F401\n")
    (pkg / "helper.py").write_text(HELPER)
    (pkg / "caller.py").write_text(CALLER)
    return pkg


def _cache_files(root: Path) -> list[Path]:
    return sorted(root.rglob("*.nbi"))


def test_an_edited_helper_recompiles_its_callers_in_another_module(tmp_path):
    """Stock numba keeps ``twice`` cached with the old ``held`` compiled in (it stamps a function
    by its own file only); here the edit reaches it on the next run, as a cold cache would."""
    pkg = _mini_package(tmp_path / "a")
    code = "from slipmj.caller import twice; print(twice())"
    assert _run(code, tmp_path / "a", tmp_path / "home") == "2.0"
    assert any(p.name.startswith("caller.twice") for p in _cache_files(pkg))  # it was cached
    assert _run(code, tmp_path / "a", tmp_path / "home") == "2.0"  # (from the cache)
    (pkg / "helper.py").write_text(HELPER.replace("1.0", "1.5"))
    edited = _run(code, tmp_path / "a", tmp_path / "home")
    cold = _mini_package(tmp_path / "b")
    (cold / "helper.py").write_text(HELPER.replace("1.0", "1.5"))
    assert edited == "3.0" == _run(code, tmp_path / "b", tmp_path / "home")


def test_a_read_only_installation_caches_in_the_users_directory(tmp_path):
    """site-packages read-only: no ``__pycache__`` can be made beside the sources (a file of
    that name stands in for the permission, which root would override)."""
    pkg = _mini_package(tmp_path / "site")
    (pkg / "__pycache__").write_text("")
    for p in (pkg, *pkg.iterdir()):
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    try:
        code = "from slipmj.caller import twice; print(twice())"
        assert _run(code, tmp_path / "site", tmp_path / "home") == "2.0"
        assert not _cache_files(pkg)
        cached = _cache_files(tmp_path / "home" / "slipmj")
        assert any(p.name.startswith("caller.twice") for p in cached)
        assert _run(code, tmp_path / "site", tmp_path / "home") == "2.0"
    finally:
        for p in (pkg, *pkg.iterdir()):
            p.chmod(p.stat().st_mode | stat.S_IWUSR)


def test_importing_slipmj_sets_no_environment_variable():
    code = ("import os; before = dict(os.environ); import slipmj; "
            "print(sorted(set(os.environ.items()) ^ set(before.items())))")
    assert _run(code, ROOT, Path(os.environ.get("XDG_CACHE_HOME", "~")).expanduser()) == "[]"


def _copy_slipmj(dest: Path, source: Path = ROOT) -> Path:
    """slipmj (from the project, or from another copy) without any compiled cache."""
    skip = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc")
    shutil.copytree(source / "slipmj", dest / "slipmj", ignore=skip)
    if (source / "models").is_dir():  # (the MuJoCo model files, if outside the package)
        shutil.copytree(source / "models", dest / "models", ignore=skip)
    return dest / "slipmj"


GAIT = ("import slipmj; r = slipmj.simulate(slipmj.GaitInit(speed=5.0, vy0=0.9, "
        "attack_deg=68.0, phi0=0.3, lp0=0.1), slipmj.FixedAttack(68.0), engine='{engine}', "
        "settings=slipmj.RunSettings(steps=4)); print(repr(r.steps[-1].apex_y), "
        "repr(r.steps[-1].td_t))")


@pytest.mark.slow
@pytest.mark.parametrize(("engine", "name", "old", "new"), [
    ("analytic", "analytic/dynamics.py", "a = k_over_m * (", "a = 1.1 * k_over_m * ("),
    ("mujoco", "swing.py", "seg[1] = phi\n", "seg[1] = phi + 0.02\n"),
], ids=["stance-stiffness", "held-angle"])
def test_an_edit_in_a_copy_of_the_package_changes_the_next_run(tmp_path, engine, name, old,
                                                               new):
    """The issue's two edits in a copy of the package: the stiffness in ``dynamics.flow``
    (analytic stance, inlined into the unrolled integrator step of another module) and the
    held angle of ``swing.hold_segment`` (the swing legs MuJoCo's hip servos track); each
    changes the next run's result, which equals a run from a cold cache."""
    code = GAIT.format(engine=engine)
    pkg = _copy_slipmj(tmp_path / "warm")
    home = tmp_path / "home"
    before = _run(code, tmp_path / "warm", home)
    text = (pkg / name).read_text()
    assert old in text
    (pkg / name).write_text(text.replace(old, new, 1))
    after = _run(code, tmp_path / "warm", home)
    assert after != before
    cold = _copy_slipmj(tmp_path / "cold", tmp_path / "warm")  # the edited one, uncompiled
    assert not _cache_files(cold)
    assert after == _run(code, tmp_path / "cold", home)


@pytest.mark.slow
def test_two_processes_compiling_at_once_agree(tmp_path):
    """Dask workers start together on a cold cache: both compile and write, neither breaks."""
    _copy_slipmj(tmp_path / "pkg")
    code = GAIT.format(engine="analytic")
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "pkg"),
           "XDG_CACHE_HOME": str(tmp_path / "home")}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=900) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    assert outs[0][0] == outs[1][0] == _run(code, tmp_path / "pkg", tmp_path / "home") + "\n"
