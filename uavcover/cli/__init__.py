"""The `uavcover` command line: thin typer commands over library functions.

This package is the only code that reads flags and the environment and chooses paths.
Errors a user caused (`InputError`) print one line and exit with code 2. Each command
module registers its commands on `app` when imported; the heavy libraries (torch,
matplotlib, the simulator) are imported inside the commands that need them, so that
`uavcover --help` starts fast.
"""

from uavcover.cli import fly, plan, replay, research, sim, sweep  # noqa: F401  (register them)
from uavcover.cli.app import app, main

__all__ = ["app", "main"]
