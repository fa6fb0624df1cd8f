"""The run scripts under runs/ use the package's resumable sweep machinery."""
from cosmo_spmhd.sweep import Run, execute, execute_all, finished_dir, wall_seconds  # noqa: F401
