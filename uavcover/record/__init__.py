"""MCAP logs: JSON channels with Foxglove schemas, written crash-safe, read back with recovery.

A leaf package (mcap and the standard library only), importable from the mission layer up.
"""

from uavcover.record.reader import format_summary, read_summary
from uavcover.record.schemas import SCHEMAS, stamp
from uavcover.record.writer import LogSink, LogWriter

__all__ = ["SCHEMAS", "LogSink", "LogWriter", "format_summary", "read_summary", "stamp"]
