"""The project's error root. Every error a user can cause is a subclass of `UavcoverError`.

The CLI turns `InputError`s (bad configuration, arguments, files, packets) into a one-line
message and exit code 2; anything else that escapes is a bug (exit code 1).
"""

from __future__ import annotations


class UavcoverError(Exception):
    """Root of all uavcover errors."""


class InputError(UavcoverError):
    """Bad input from the user: the message names what is wrong and how to fix it (exit 2)."""


class ConfigError(InputError):
    """An invalid task, training or evaluation setting."""

    def __init__(self, field: str, problem: str, fix: str = "") -> None:
        self.field = field
        self.problem = problem
        self.fix = fix
        text = f"{field}: {problem}"
        if fix:
            text += f" ({fix})"
        super().__init__(text)

    def __reduce__(self) -> tuple[type, tuple[str, str, str]]:
        # rebuilt from its parts, not from the message: a Ray worker's error is pickled
        return (type(self), (self.field, self.problem, self.fix))


class MissionError(InputError):
    """An invalid mission file, or a mission that fails its safety check."""


class LinkError(UavcoverError):
    """A MAVLink link or protocol failure (timeouts, refusals)."""


class LogError(UavcoverError):
    """An MCAP log that cannot be read or written."""
