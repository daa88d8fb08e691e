"""tapjax: impulsive manipulation in JAX -- exact Coulomb sliding of planar bodies.

The public API is flat; implementation lives in private modules layered
geometry -> instantaneous physics -> integration -> inverse problems -> applications:

* ``_special``, ``_math`` (layer 0): elliptic integrals, safe norms, rotations.
* ``_bodies``, ``_surface`` (layer 1): shapes, support distributions, friction parameters.
* ``_friction`` (layer 2): the exact friction wrench for a twist.
* ``_sliding``, ``_axisymmetric`` (layer 3): slides to rest, trajectories, the reduced
  axisymmetric mechanics of thesis section 2.1.
* ``_inverse`` (layer 4): the twist that slides a body to a wanted displacement.
* ``_batch`` (layer 5): sharded batches and chunked, resumable sweeps.

The library never changes ``jax_enable_x64``; float64 is recommended for numerical
work (``jax.config.update("jax_enable_x64", True)``), and the ``tapjax`` command line
turns it on.
"""

from ._axisymmetric import (
    AxisymmetricTable as AxisymmetricTable,
    axisymmetric_table as axisymmetric_table,
    table_slide as table_slide,
    balance as balance,
    displacement_ratio as displacement_ratio,
    eigendirection as eigendirection,
)
from ._batch import (
    SlideTask as SlideTask,
    SolveTask as SolveTask,
    SweepResult as SweepResult,
    batch_sharding as batch_sharding,
    sweep as sweep,
    vmap_sharded as vmap_sharded,
)
from ._bodies import (
    Annulus as Annulus,
    Disk as Disk,
    Points as Points,
    Polygon as Polygon,
    PressureMap as PressureMap,
    Ring as Ring,
    annulus as annulus,
    barbell as barbell,
    disk as disk,
    is_axisymmetric as is_axisymmetric,
    points as points,
    polygon as polygon,
    pressure_map as pressure_map,
    rectangle as rectangle,
    ring as ring,
)
from ._friction import friction_wrench as friction_wrench
from ._sliding import (
    SlideResult as SlideResult,
    Trajectory as Trajectory,
    slide as slide,
    slide_trajectory as slide_trajectory,
)
from ._inverse import (
    BisectionResult as BisectionResult,
    SolveResult as SolveResult,
    equivalent_disk as equivalent_disk,
    solve_slide as solve_slide,
    thesis_bisection as thesis_bisection,
)
from ._surface import Surface as Surface

__version__ = "0.1.0"
