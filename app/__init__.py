"""ecoroute: eco-routing for battery electric vehicles."""

__version__ = "0.1.0"
