"""Benchmarks and real-data studies: ``python -m benchmarks [NAME ...]``.

Each ``bench_*.py`` module has a ``main()`` that prints its tables and ratios.
They are not part of the test run: this machine is shared and noisy, so speed
and memory targets are read from these tables, not asserted by unit tests.
"""

import app  # noqa: F401  (first: it pins BLAS to one thread before numpy loads)
