"""One experiment on the engine: making and settling a bed, the vibrated bed (``simulate``),
the angle of repose, single collisions, one seed on the tray in the DEM."""
