"""ecoroute: eco-routing for battery electric vehicles."""

import os

# One BLAS thread unless the user says otherwise: the hot paths are numpy operations on
# arrays of 10³–10⁴ elements, where a threaded BLAS only adds hand-off costs, and on a
# shared 2-core machine its spinning threads contend with the server's own (measured:
# a warm /route p50 of ~230 ms against ~35 ms with one thread while another process
# kept the cores busy; benchmarks/bench_route_scale.py). It takes effect when numpy is
# first imported after this package, as in the service, the CLI and the tests.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
