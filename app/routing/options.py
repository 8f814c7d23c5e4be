"""What a route request may vary: the driver, the signals, k, the battery (one type)."""

from __future__ import annotations

from dataclasses import dataclass

from app.routing.weights import SIGNAL_MODES
from app.synthesis import DriverModel
from app.synthesis.driver import DEFAULT_MAX_ACCEL, MaxAccel


@dataclass(frozen=True)
class RouteOptions:
    """What a route request may vary (all optional in the HTTP contract).

    ``max_accel_mps2`` is a :class:`~app.synthesis.driver.MaxAccel` (a plain number is
    taken as one, checked against its bounds) and is passed as such to the weights and the
    re-synthesis.
    """

    max_accel_mps2: MaxAccel = DEFAULT_MAX_ACCEL
    signals: str = "red"
    p_red: float = 0.5
    k: int = 3
    dt_s: float = 0.1
    vehicle_limits: bool = True
    """Cap the driver's wish by what the vehicle can deliver (False: the thesis's wish alone)."""
    soc_start_pct: float | None = None
    """State of charge at the start, % of the usable capacity (None: no battery figures)."""
    soc_reserve_pct: float = 10.0
    """The least SoC a route may reach and be ``reachable``, %."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_accel_mps2", MaxAccel(self.max_accel_mps2))
        soc = self.soc_start_pct
        if soc is not None and not 0.0 <= soc <= 100.0:
            msg = f"soc_start_pct must be within 0..100, got {soc}"
            raise ValueError(msg)
        if not 0.0 <= self.soc_reserve_pct <= 100.0:
            msg = f"soc_reserve_pct must be within 0..100, got {self.soc_reserve_pct}"
            raise ValueError(msg)
        if soc is not None and self.soc_reserve_pct > soc:
            msg = f"soc_reserve_pct {self.soc_reserve_pct} is above soc_start_pct {soc}"
            raise ValueError(msg)
        if self.signals not in SIGNAL_MODES:
            msg = f"signals must be one of {', '.join(SIGNAL_MODES)}, got {self.signals!r}"
            raise ValueError(msg)
        if not 0.0 <= self.p_red <= 1.0:
            msg = f"p_red must be in [0, 1], got {self.p_red}"
            raise ValueError(msg)
        if not 1 <= self.k <= 10:
            msg = f"k must be between 1 and 10, got {self.k}"
            raise ValueError(msg)

    @property
    def driver(self) -> DriverModel:
        """The driver these options describe (the Calibrated Hill Model at ``max_accel``)."""
        return self.max_accel_mps2.driver()
