"""Provenance recorded in every log: package version, git revision, platform."""
from __future__ import annotations

import datetime as _dt
import functools
import importlib.metadata
import json
import os
import platform
import subprocess
import sys

__all__ = ["package_version", "git_revision", "installed_revision", "revision_text", "provenance", "utc_now"]


def package_version() -> str:
    """``shooting.__version__`` (the package is imported lazily, never the engine)."""
    try:
        from shooting import __version__
    except ImportError:  # pragma: no cover - logging_tools used on its own
        return "unknown"
    return str(__version__)


@functools.lru_cache(maxsize=1)
def git_revision() -> tuple[str | None, bool | None]:
    """``(revision, dirty)`` of the checkout holding this package, or ``(None, None)``.

    ``dirty`` is True when tracked files differ from the revision.  Looked up
    once per process (two ``git`` calls, a 5 s timeout each).
    """
    here = os.path.dirname(os.path.abspath(__file__))
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}

    def git(*args):
        out = subprocess.run(["git", *args], cwd=here, capture_output=True, text=True,
                             timeout=5, env=env)
        return out.stdout.strip() if out.returncode == 0 else None

    try:
        top = git("rev-parse", "--show-toplevel")
        # a pip-installed copy may sit inside some other repository (a virtualenv in a checkout):
        # only a checkout that holds this very package counts
        if top is None or os.path.realpath(os.path.join(top, "logging_tools")) != os.path.realpath(here):
            return installed_revision(), None
        rev = git("rev-parse", "HEAD")
        if rev is None:
            return installed_revision(), None
        status = git("status", "--porcelain", "--untracked-files=no")
        return rev, (None if status is None else bool(status))
    except (OSError, subprocess.SubprocessError):
        return installed_revision(), None


def installed_revision() -> str | None:
    """The commit pip recorded when the package was installed from a git URL (PEP 610
    ``direct_url.json``, ``vcs_info.commit_id``), or None."""
    try:
        text = importlib.metadata.distribution("shooting").read_text("direct_url.json")
        info = json.loads(text or "{}")
    except (importlib.metadata.PackageNotFoundError, ValueError, OSError):
        return None
    return (info.get("vcs_info") or {}).get("commit_id") or None


def revision_text() -> str:
    """One line for the logs: the git revision (with ``+dirty``), or the package version and
    "not a git checkout" when the package is installed (pip) outside a checkout."""
    rev, dirty = git_revision()
    if rev:
        return rev + ("+dirty" if dirty else "")
    return f"shooting {package_version()}, not a git checkout"


def utc_now() -> str:
    """The current UTC time, ISO 8601 with microseconds."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat()


@functools.lru_cache(maxsize=1)
def _static() -> tuple:
    import numpy

    rev, dirty = git_revision()
    info = {
        "name": "shooting",
        "version": package_version(),
        "git_revision": rev or "",
        "git_dirty": "" if dirty is None else str(dirty).lower(),
        "revision": revision_text(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "platform": platform.platform(),
    }
    for dist in ("mcap", "rerun-sdk"):
        try:
            info[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            pass
    return tuple(info.items())


def provenance() -> dict[str, str]:
    """Key/value strings for the MCAP ``package`` metadata record (and the rerun metadata).

    ``name``, ``version`` (``shooting.__version__``), ``git_revision`` (empty
    outside a checkout unless pip recorded the commit), ``git_dirty``, ``revision`` (the
    revision, or "shooting <version>, not a git checkout"), ``python``, ``numpy``, ``platform``,
    ``mcap``, ``rerun-sdk``, ``argv`` and ``created_utc``.
    """
    return {**dict(_static()), "argv": " ".join(sys.argv), "created_utc": utc_now()}
