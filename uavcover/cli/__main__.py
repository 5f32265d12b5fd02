"""`python -m uavcover.cli`: the same as the `uavcover` command."""

from uavcover.cli.app import main

main()
