"""Files: output folders and CSV/JSON writers, checkpoints, ParaView (VTK) series,
trajectories and their animation, the figures of a run. They read engine state only
through :class:`vibroseed.engine.Engine`'s public attributes and methods."""
