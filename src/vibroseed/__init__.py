"""vibroseed: DEM simulation and design of vibrating air-suction seed-metering devices."""

__version__ = "0.1.0"
