"""Batches and sweeps (layer 5): sharding over local devices, picklable tasks, chunked
resumable sweeps with any ``concurrent.futures``-style executor.  The names are also
exported flat from :mod:`tapjax`."""

from .sharding import batch_sharding as batch_sharding, vmap_sharded as vmap_sharded
from .sweep import SweepResult as SweepResult, sweep as sweep
from .tasks import SlideTask as SlideTask, SolveTask as SolveTask
