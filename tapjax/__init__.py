"""tapjax: impulsive manipulation in JAX -- strike a planar object so that it slides, under
Coulomb friction from its support distribution, to a wanted position and orientation.

The public API is flat (``tapjax.slide``, ``tapjax.strike``, ``tapjax.tap``, ...); the
implementation lives in subpackages by concept, each importing only from the layers
below it (``tests/test_layers.py`` keeps this true):

====  =========================  ==========================================================
 0    ``_core``                  pytree idiom, validation, safe maths, special functions,
                                 quadrature, Runge-Kutta step, root finders and implicit
                                 differentiation, explicit-Jacobian autodiff, status codes
 1    ``_geometry``              the body protocol and the bodies (disk, ring, annulus,
                                 ellipse, polygon, point sets, pressure maps), boundaries
 2    ``_sliding``, ``_impact``  surface, friction, slides to rest, trajectories, reduced
                                 axisymmetric mechanics and its table, inverse sliding;
                                 collision laws, contact model, strikers, strikes, inverse
                                 impact, impact cones
 3    ``_tap``                   a strike followed by a slide
 4    ``fitting``, ``planning``, applications (public namespaces)
      ``vibratory``, ``devices``
 5    ``batch``, ``cli``         sharded batches and sweeps; the command line
====  =========================  ==========================================================

Frames: twists and impulses are world-frame unless the name says ``_body``; body-frame
quantities (contact points, normals, boundary parameters) belong to the body.  Every
fallible routine returns a ``status`` (:data:`RESULTS`) and takes ``throw=``.

The library never changes ``jax_enable_x64``; float64 is recommended for numerical
work (``jax.config.update("jax_enable_x64", True)``), and the ``tapjax`` command line
turns it on.
"""

from ._core.status import RESULTS as RESULTS
from ._geometry.axisymmetric import (
    Annulus as Annulus,
    Disk as Disk,
    RadialSupport as RadialSupport,
    Ring as Ring,
    annulus as annulus,
    disk as disk,
    disk_profile as disk_profile,
    radial_support as radial_support,
    ring as ring,
    ring_profile as ring_profile,
)
from ._geometry.body import Body as Body, is_axisymmetric as is_axisymmetric
from ._geometry.boundary import boundary_contact as boundary_contact, contact_normal as contact_normal
from ._geometry.ellipse import Ellipse as Ellipse, ellipse as ellipse
from ._geometry.points import (
    Points as Points,
    PressureMap as PressureMap,
    barbell as barbell,
    points as points,
    pressure_map as pressure_map,
)
from ._geometry.polygon import Polygon as Polygon, polygon as polygon, rectangle as rectangle
from ._impact.collision_law import (
    IMPACT_MODES as IMPACT_MODES,
    INVALID_IMPACT as INVALID_IMPACT,
    RESTITUTION_LAWS as RESTITUTION_LAWS,
    ImpactImpulse as ImpactImpulse,
    impact_energy_change as impact_energy_change,
    impact_impulse as impact_impulse,
    tangential_restitution_impulse as tangential_restitution_impulse,
)
from ._impact.cones import (
    ContactChoice as ContactChoice,
    RatioSet as RatioSet,
    contact_point_mapping as contact_point_mapping,
    directed_ratio_set as directed_ratio_set,
    edge_ratio_sets as edge_ratio_sets,
    in_impact_cone as in_impact_cone,
    velocity_ratio as velocity_ratio,
)
from ._impact.contact_model import CONTACT_LAWS as CONTACT_LAWS, ContactModel as ContactModel
from ._impact.inverse import (
    ModeRanges as ModeRanges,
    StrikerSetting as StrikerSetting,
    TwistSetting as TwistSetting,
    impact_mode_ranges as impact_mode_ranges,
    strike_for_impulse as strike_for_impulse,
    strike_for_twist as strike_for_twist,
)
from ._impact.strike import (
    Collision as Collision,
    StrikeResult as StrikeResult,
    collide as collide,
    contact_frame as contact_frame,
    impact_parameters as impact_parameters,
    strike as strike,
)
from ._impact.striker import Striker as Striker
from ._sliding.bisection import BisectionResult as BisectionResult, thesis_bisection as thesis_bisection
from ._sliding.friction import friction_wrench as friction_wrench
from ._sliding.integrator import SlideOptions as SlideOptions
from ._sliding.inverse import (
    SolveOptions as SolveOptions,
    SolveResult as SolveResult,
    equivalent_disk as equivalent_disk,
    solve_slide as solve_slide,
)
from ._sliding.inverse_batch import solve_slide_batch as solve_slide_batch
from ._sliding.reduced import (
    balance as balance,
    displacement_ratio as displacement_ratio,
    eigendirection as eigendirection,
)
from ._sliding.slide import SlideResult as SlideResult, slide as slide, slide_batch as slide_batch
from ._sliding.surface import Surface as Surface
from ._sliding.table import (
    AxisymmetricTable as AxisymmetricTable,
    axisymmetric_table as axisymmetric_table,
    table_slide as table_slide,
)
from ._sliding.trajectory import Trajectory as Trajectory, slide_trajectory as slide_trajectory
from ._tap.tap import TapResult as TapResult, tap as tap
from .devices import (
    Calibration as Calibration,
    Device as Device,
    DoubleImpact as DoubleImpact,
    TapLimits as TapLimits,
    ThesisSetup as ThesisSetup,
    calibrate as calibrate,
    double_impact as double_impact,
    pendulum_speed as pendulum_speed,
    speed_for_translation as speed_for_translation,
    tap_limits as tap_limits,
    thesis_device as thesis_device,
    thesis_setup as thesis_setup,
)
from .planning import (
    PLANNED_KINDS as PLANNED_KINDS,
    PLANNER_KINDS as PLANNER_KINDS,
    REACH_REASONS as REACH_REASONS,
    PositioningNoise as PositioningNoise,
    PositioningRun as PositioningRun,
    simulate_positioning as simulate_positioning,
    simulate_positioning_batch as simulate_positioning_batch,
    StaircasePlanner as StaircasePlanner,
    staircase_planner as staircase_planner,
    Reachability as Reachability,
    Subgoal as Subgoal,
    Tap as Tap,
    make_planner as make_planner,
    planner as planner,
    max_rotation_ratio as max_rotation_ratio,
    one_tap_reachable as one_tap_reachable,
    two_tap_subgoal as two_tap_subgoal,
    ReachableCone as ReachableCone,
    reachable_cone as reachable_cone,
    two_tap_region as two_tap_region,
    local_two_tap_set as local_two_tap_set,
    GeneralReachability as GeneralReachability,
    one_tap_reachable_general as one_tap_reachable_general,
    DirectionalCone as DirectionalCone,
    StaircasePlan as StaircasePlan,
    directional_cone as directional_cone,
    spanning_distance as spanning_distance,
    staircase_distance as staircase_distance,
    staircase_points as staircase_points,
    staircase_two_tap as staircase_two_tap,
    ChainSensitivity as ChainSensitivity,
    NominalTap as NominalTap,
    OffsetTap as OffsetTap,
    PoseUncertainty as PoseUncertainty,
    TapSensitivity as TapSensitivity,
    central_impact_sensitivity as central_impact_sensitivity,
    nominal_tap as nominal_tap,
    offset_tap as offset_tap,
    pose_uncertainty as pose_uncertainty,
    tap_sensitivity as tap_sensitivity,
)
from .batch import (
    SlideTask as SlideTask,
    SolveTask as SolveTask,
    SweepResult as SweepResult,
    batch_sharding as batch_sharding,
    sweep as sweep,
    vmap_sharded as vmap_sharded,
)
from .fitting import (
    Identifiability as Identifiability,
    ImpactData as ImpactData,
    ImpactFit as ImpactFit,
    SlideFit as SlideFit,
    SummaryFit as SummaryFit,
    ThesisEstimate as ThesisEstimate,
    Trial as Trial,
    TrialLogError as TrialLogError,
    TrialSet as TrialSet,
    compare_fits as compare_fits,
    fit_impact_model as fit_impact_model,
    fit_slides as fit_slides,
    fit_summary as fit_summary,
    load_trials as load_trials,
    save_trials as save_trials,
    simulate_trials as simulate_trials,
    thesis_estimates as thesis_estimates,
    velocity_profiles as velocity_profiles,
    impact_data_from_arrays as impact_data_from_arrays,
    load_impact_dataset as load_impact_dataset,
    predict_impulses as predict_impulses,
    relative_impulse_error as relative_impulse_error,
)
from .vibratory import (
    FixedPoint as FixedPoint,
    IntermittentTapping as IntermittentTapping,
    LimitingCases as LimitingCases,
    RepeatedTaps as RepeatedTaps,
    StrikerMotion as StrikerMotion,
    TappingBand as TappingBand,
    continuous_tapping_speed as continuous_tapping_speed,
    exact_map as exact_map,
    fixed_point as fixed_point,
    holmes_map as holmes_map,
    intermittent_tapping as intermittent_tapping,
    limiting_cases as limiting_cases,
    net_cor_distance as net_cor_distance,
    periodicity as periodicity,
    repeated_taps as repeated_taps,
    return_map_jacobian as return_map_jacobian,
    stable_tapping_band as stable_tapping_band,
    TappingResult as TappingResult,
    drift_velocity as drift_velocity,
    simulate_bouncing as simulate_bouncing,
    simulate_tapping as simulate_tapping,
    simulate_tapping_batch as simulate_tapping_batch,
)

__version__ = "0.2.0"
