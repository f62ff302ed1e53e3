"""Many runs: sweeps on dask.distributed, the design studies' evaluators, optimisation,
calibration, the paper's reproduction and its report, the single-seed study, benchmarks."""
