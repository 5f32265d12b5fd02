"""The cell code map's values: bits 0-1 hold the coverage state, bit 2 the blocked flag."""

UNSEEN = 0  # needs coverage, not seen yet
SEEN = 1  # seen by some agent
FREE_OF_NEED = 2  # needs no coverage (outside the area, off-map, out of every sensor's reach)
COVERAGE_BITS = 3
BLOCKED = 4  # obstacle, outside the area, or off-map
