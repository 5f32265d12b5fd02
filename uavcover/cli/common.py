"""Small helpers the commands share: the one-line failure, flag parsing, provenance, paths."""

from __future__ import annotations

import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import NoReturn

import typer

from uavcover import __version__

#: The repository a development install runs from (where `git rev-parse` looks).
_REPO = Path(__file__).resolve().parents[2]


def fail(message: str) -> NoReturn:
    """Print `error: message` on stderr and exit with code 2 (bad input)."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def parse_sensors(text: str | None) -> tuple[int, ...] | None:
    """'7,7,9' -> (7, 7, 9); None or '' -> None (the task's default)."""
    if text is None or text == "":
        return None
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        fail(f"--sensors: {text!r} is not a comma-separated list of odd integers (e.g. 7,7,9)")


def git_revision(short: bool = False) -> str:
    """The checkout's HEAD commit, or "unknown" outside a git checkout (an installed wheel)."""
    args = ["git", "-C", str(_REPO), "rev-parse", *(["--short"] if short else []), "HEAD"]
    try:
        rev = subprocess.run(args, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (rev.stdout.strip() or "unknown") if rev.returncode == 0 else "unknown"


def provenance() -> dict[str, str]:
    """Versions and git revision for a log's metadata (the CLI reads the environment)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"uavcover": __version__, "python": platform.python_version()}
    for dist in ("numpy", "shapely", "pyproj", "mcap", "pydantic"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "missing"
    out["git_revision"] = git_revision()
    out["argv"] = " ".join(sys.argv)
    return out


def default_out_dir(output: str | None, name: str) -> Path:
    """`OUTPUT/NAME-<UTC time>`, the folder a run writes to when no --out is given."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    return Path(output or "logs") / f"{name}-{stamp}"


def read_signing_key(key_file: str | None) -> bytes | None:
    """The MAVLink 2 signing key from `key_file`, else from $UAVCOVER_SIGNING_KEY, else None.

    Never from a flag's value: a command line is visible to every user of the machine
    (`ps`). InputError names the source, never the key.
    """
    import os

    from uavcover.link.signing import KEY_ENV, parse_key, read_key_file

    if key_file:
        return read_key_file(key_file)
    if os.environ.get(KEY_ENV):
        return parse_key(os.environ[KEY_ENV], KEY_ENV)
    return None
