"""The driver option a request sets: the peak acceleration ``max_accel``, declared once.

:class:`MaxAccel` holds its default, bounds, unit and description; the HTTP schemas
(:mod:`app.api.deps`), :class:`~app.routing.router.RouteOptions` and the cost model
take the value as this type, so a range or default is never written twice::

    a = MaxAccel(3.0)            # a float in m/s², checked against the bounds
    a.driver()                   # the Calibrated Hill driver with that peak
    MaxAccel.MIN_MPS2, MaxAccel.MAX_MPS2, MaxAccel.DEFAULT_MPS2
"""

from __future__ import annotations

import math
from typing import ClassVar

from app.synthesis.hill import DriverModel


class MaxAccelError(ValueError):
    """A peak acceleration outside :class:`MaxAccel`'s bounds (or not a number)."""


class MaxAccel(float):
    """The driver's peak acceleration, m/s²: speeding up and braking (thesis §1.3).

    A float (it is used as one by the synthesis and the weights) that exists only inside
    its bounds. ``MaxAccel()`` is the default.

    Raises
    ------
    MaxAccelError
        If the value is not a finite number in [``MIN_MPS2``, ``MAX_MPS2``].
    """

    FIELD: ClassVar[str] = "max_accel"
    """Its name in the HTTP contract (a number in m/s²)."""
    DEFAULT_MPS2: ClassVar[float] = 2.5
    """The thesis's brisk driver (1.5 calm, 3.5 aggressive)."""
    MIN_MPS2: ClassVar[float] = 0.3
    MAX_MPS2: ClassVar[float] = 6.0
    """Bounds: from a crawl to beyond what a road car's tyres hold on a dry road."""
    UNIT: ClassVar[str] = "m/s²"
    DESCRIPTION: ClassVar[str] = (
        "driver's peak acceleration, m/s² (0.3–6), for speeding up and braking "
        "(thesis: 1.5 calm, 2.5 brisk, 3.5 aggressive)"
    )

    def __new__(cls, value: float = DEFAULT_MPS2) -> MaxAccel:
        if isinstance(value, cls):
            return value
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if not (math.isfinite(v) and cls.MIN_MPS2 <= v <= cls.MAX_MPS2):
            msg = (
                f"{cls.FIELD} must be a number in [{cls.MIN_MPS2:g}, {cls.MAX_MPS2:g}] "
                f"{cls.UNIT}, got {value!r}"
            )
            raise MaxAccelError(msg)
        return super().__new__(cls, v)

    def __repr__(self) -> str:
        return f"MaxAccel({float(self)!r})"

    @property
    def mps2(self) -> float:
        """The value as a plain float, m/s²."""
        return float(self)

    def driver(self) -> DriverModel:
        """The Calibrated Hill driver (:class:`~app.synthesis.hill.DriverModel`) with this
        peak acceleration."""
        return DriverModel.calibrated_hill(float(self))

    def quantized(self, step_mps2: float) -> MaxAccel:
        """This value at the nearest multiple of ``step_mps2`` (0: unchanged), within the
        bounds (a weight set's key)."""
        if step_mps2 <= 0:
            return self
        q = round(round(float(self) / step_mps2) * step_mps2, 10)
        return MaxAccel(min(max(q, self.MIN_MPS2), self.MAX_MPS2))


DEFAULT_MAX_ACCEL = MaxAccel()
"""The default driver option (``MaxAccel.DEFAULT_MPS2``), for parameter defaults."""
