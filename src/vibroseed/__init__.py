"""vibroseed: DEM simulation and design of vibrating air-suction seed-metering devices."""

__version__ = "0.2.0"
