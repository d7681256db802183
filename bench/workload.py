"""The reference workload of the benchmarks.

Capacity 100,000; uint8 observations of MinAtar's shape (10, 10, 4); int64 actions; a stream
that revisits 1,024 distinct states, so the state-keyed samplers have real buckets.
"""

CAPACITY = 100_000
OBS_SHAPE = (10, 10, 4)
DISTINCT_STATES = 1024
