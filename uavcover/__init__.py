"""uavcover: coverage mission planning for heterogeneous UAV teams."""

__version__ = "0.1.0"
