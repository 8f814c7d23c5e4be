"""ecoroute: eco-routing for battery electric vehicles."""

import os

# One BLAS thread unless the user says otherwise: the hot paths are numpy operations on
# arrays of 10³–10⁴ elements, where a threaded BLAS only adds hand-off costs and its
# spinning threads contend with the server's own (docs/routing_scale.md measures it).
# It takes effect when numpy is first imported after this package, as in the service,
# the CLI and the tests.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
