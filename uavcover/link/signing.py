"""MAVLink 2 signing keys: from a key file or an environment variable, never from argv.

A key is 32 bytes. A key file holds either 64 hex digits (whitespace ignored) or the 32
raw bytes; the environment variable holds 64 hex digits. Keys never go into logs: the
raw channel of a flight log records frames with their signatures, which cannot be turned
back into the key.
"""

from __future__ import annotations

from pathlib import Path

from uavcover.errors import InputError

#: The environment variable `uavcover fly` reads a signing key from (64 hex digits).
KEY_ENV = "UAVCOVER_SIGNING_KEY"


def parse_key(text: str, source: str) -> bytes:
    """64 hex digits -> 32 bytes; InputError naming `source` (never the key) if malformed."""
    try:
        key = bytes.fromhex("".join(text.split()))
    except ValueError:
        raise InputError(f"{source}: a signing key is 64 hexadecimal digits") from None
    if len(key) != 32:
        raise InputError(f"{source}: {len(key)} bytes; a signing key is 32 bytes (64 hex digits)")
    return key


def read_key_file(path: str | Path) -> bytes:
    """The key in a file (64 hex digits, or 32 raw bytes)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise InputError(f"--signing-key-file: cannot read {path} ({err.strerror})") from None
    if len(data) == 32:
        try:
            data.decode("ascii")
        except UnicodeDecodeError:
            return data
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        raise InputError(
            f"--signing-key-file: {path} is neither 64 hex digits nor 32 bytes"
        ) from None
    return parse_key(text, f"--signing-key-file {path}")
