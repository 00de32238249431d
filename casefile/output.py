"""Writing results: atomic files and the provenance block every result carries.

Every writer here puts the content in a temporary file in the target's
directory and renames it into place (``os.replace`` is atomic on POSIX), so an
interrupted run never leaves a half-written result.
"""
from __future__ import annotations

import contextlib
import csv
import functools
import hashlib
import io
import json
import os
import platform
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .schema import Case, case_hash, case_to_dict

LIBRARIES = ("numpy", "scipy", "gmsh", "scikit-fem", "meshio", "matplotlib", "shapely", "ezdxf",
             "tqdm", "dask", "distributed")
ROOT = Path(__file__).resolve().parent.parent


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``git describe --always --dirty`` of the source tree, or the package version."""
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"], cwd=ROOT,
                             capture_output=True, text=True, timeout=10)
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return "0.1.0+nogit"


SOURCE_PACKAGES = ("casefile", "conjugate", "meshing", "fem", "pipeline")


def source_hash(root: Path = ROOT) -> str:
    """SHA-256 (first 16 hex digits) of the code that computes results: every ``*.py`` under the
    source packages (``casefile``, ``conjugate``, ``meshing``, ``fem``, ``pipeline``) and the pinned
    ``requirements.lock``, path and content, in sorted path order.

    Unlike :func:`code_version` (a git description, which every commit changes) it does not move
    when only the README, the docs, the tests or a case file change, so a study's cache survives
    a documentation commit and is invalidated by exactly the changes that can change a number."""
    h = hashlib.sha256()
    files = sorted(p for pkg in SOURCE_PACKAGES for p in (Path(root) / pkg).rglob("*.py"))
    files += [Path(root) / "requirements.lock"] if (Path(root) / "requirements.lock").is_file() else []
    for p in files:
        rel = p.relative_to(root).as_posix()
        h.update(rel.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def library_versions() -> dict[str, str]:
    vers = {"python": platform.python_version()}
    for lib in LIBRARIES:
        try:
            vers[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            vers[lib] = "not installed"
    return vers


def provenance(case: Case) -> dict[str, Any]:
    """Case name, resolved case, its hash, code and library versions."""
    return {
        "case_name": case.name,
        "case_hash": case_hash(case),
        "case": case_to_dict(case),
        "code_version": code_version(),
        "source_hash": source_hash(),
        "libraries": library_versions(),
    }


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.bool_,)):
        return bool(o)
    if isinstance(o, tuple):
        return list(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it into place on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path: str | Path, obj: Any) -> Path:
    return write_text(path, json.dumps(obj, indent=2, default=_jsonable) + "\n")


def write_csv(path: str | Path, header: list[str], columns: list[np.ndarray | list], fmt: str = "%.12g") -> Path:
    """Columns of equal length as CSV; numbers with ``fmt``, strings as they are."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    n = len(columns[0]) if columns else 0
    cols = [[(fmt % v) if isinstance(v, (float, np.floating)) else v for v in c] for c in columns]
    for i in range(n):
        w.writerow([c[i] for c in cols])
    return write_text(path, buf.getvalue())


def save_figure(fig, path: str | Path, dpi: int = 130) -> Path:
    """Save a matplotlib figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png", bbox_inches="tight")
    plt.close(fig)
    return Path(path)
