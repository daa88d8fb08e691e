"""tapjax: impulsive manipulation in JAX -- exact Coulomb sliding of planar bodies.

The public API is flat; implementation lives in private modules layered
geometry -> instantaneous physics -> integration -> inverse problems -> applications:

* ``_special``, ``_math`` (layer 0): elliptic integrals, safe norms, rotations.
* ``_bodies``, ``_surface`` (layer 1): shapes, support distributions, friction parameters.
* ``_boundary`` (layer 1): contact points and inward normals on a body's outline.
* ``_friction``, ``_impact``, ``_strike`` (layer 2): the exact friction wrench for a
  twist; one frictional collision (Appendix A); strikers and collisions of bodies
  (``_strike`` builds on ``_impact``).
* ``_sliding``, ``_axisymmetric`` (layer 3): slides to rest, trajectories, the reduced
  axisymmetric mechanics of thesis section 2.1.
* ``_inverse``, ``_impact_inverse``, ``_cones`` (layer 4): the twist that slides a body
  to a wanted displacement; the strike that gives a wanted impulse; what a strike can
  produce (velocity ratios, impact cones, contact-point mapping, Ch. 3).
* ``_impact_data`` (layer 5): loading measured impacts and fitting the impact model.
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
from ._boundary import boundary_contact as boundary_contact, contact_normal as contact_normal
from ._cones import (
    ContactChoice as ContactChoice,
    RatioSet as RatioSet,
    contact_point_mapping as contact_point_mapping,
    directed_ratio_set as directed_ratio_set,
    edge_ratio_sets as edge_ratio_sets,
    in_impact_cone as in_impact_cone,
    velocity_ratio as velocity_ratio,
)
from ._friction import friction_wrench as friction_wrench
from ._impact import (
    IMPACT_MODES as IMPACT_MODES,
    INVALID_IMPACT as INVALID_IMPACT,
    RESTITUTION_LAWS as RESTITUTION_LAWS,
    ImpactImpulse as ImpactImpulse,
    impact_energy_change as impact_energy_change,
    impact_impulse as impact_impulse,
    tangential_restitution_impulse as tangential_restitution_impulse,
)
from ._impact_data import (
    ImpactData as ImpactData,
    ImpactFit as ImpactFit,
    fit_impact_model as fit_impact_model,
    impact_data_from_arrays as impact_data_from_arrays,
    load_impact_dataset as load_impact_dataset,
    predict_impulses as predict_impulses,
    relative_impulse_error as relative_impulse_error,
)
from ._impact_inverse import (
    ModeRanges as ModeRanges,
    StrikerSetting as StrikerSetting,
    impact_mode_ranges as impact_mode_ranges,
    TwistSetting as TwistSetting,
    strike_for_impulse as strike_for_impulse,
    strike_for_twist as strike_for_twist,
)
from ._strike import (
    Collision as Collision,
    StrikeResult as StrikeResult,
    Striker as Striker,
    collide as collide,
    contact_frame as contact_frame,
    impact_parameters as impact_parameters,
    strike as strike,
)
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
