"""Tap planning and closed-loop positioning (layer 4; thesis Ch. 4 and 7, the device
limits of Ch. 5).  Planners compose the public physics (:func:`tapjax.tap`,
:func:`tapjax.solve_slide`, :func:`tapjax.strike_for_twist`,
:func:`tapjax.directed_ratio_set`) and may import only from ``_core``, ``_geometry``,
``_sliding``, ``_impact``, ``_tap`` and ``devices`` (a planner plans for a device).

Reachability and planning (axisymmetric bodies, thesis Ch. 4 and section 7.2):
:func:`one_tap_reachable` (inside the impact cone and the device's speed range, and why
not), :func:`max_rotation_ratio` (the reachable displacement cone), :func:`two_tap_subgoal`
(the closest feasible subgoal, Fig. 7.3), :func:`reachable_cone` / :func:`two_tap_region` /
:func:`local_two_tap_set` (the cone with the device's translation range per ratio, its
backprojection, the two-tap set of Fig. 4.1 and the local set of Fig. 4.2), the spiral
staircase of one-direction taps (:func:`directional_cone`, :func:`staircase_distance`,
:func:`staircase_two_tap`; section 4.2.1), :func:`one_tap_reachable_general` (any convex
body: solve, impact cone, strike; section 4.2) and :func:`make_planner` (``tapjax.planner``: a
callable pytree ``plan(pose, goal, tolerance=None) -> Tap``, the tolerance traced; kind
``"exact-two-tap"``; :func:`planner` fills in the thesis's set-up, :func:`tapjax.thesis_setup`).  :func:`simulate_positioning` runs a planner in closed
loop (:func:`simulate_positioning_batch`: a Monte-Carlo batch with refilled lanes) in a
perturbed world (the positioning experiments of section 7.2, simulated);
:func:`staircase_planner` plans a square or polygon on its equivalent disk with the
staircase taps of section 4.2.1, for the same simulator.

The sensitivity of a tap (section 7.3.2) -- :func:`tap_sensitivity` (the Jacobian
of a tap's final pose with respect to the striker's offset, angle and speed and to the
physical parameters, by ``jacfwd`` through the whole tap), :func:`nominal_tap` and
:func:`offset_tap` (the strike for a wanted displacement, and the tap of a displaced
striker), :func:`pose_uncertainty` (covariance propagation and error ellipses) and
:func:`central_impact_sensitivity` (the thesis's hand-assembled chain, Eqs. 7.10-7.22)."""

from .backprojection import (
    ReachableCone as ReachableCone,
    local_two_tap_set as local_two_tap_set,
    reachable_cone as reachable_cone,
    two_tap_region as two_tap_region,
)
from .general_reachability import (
    GeneralReachability as GeneralReachability,
    one_tap_reachable_general as one_tap_reachable_general,
)
from .planners import (
    PLANNED_KINDS as PLANNED_KINDS,
    PLANNER_KINDS as PLANNER_KINDS,
    Tap as Tap,
    make_planner as make_planner,
    planner as planner,
)
from .staircase_planner import StaircasePlanner as StaircasePlanner, staircase_planner as staircase_planner
from .positioning import (PositioningNoise as PositioningNoise, PositioningRun as PositioningRun,
                          simulate_positioning as simulate_positioning,
                          simulate_positioning_batch as simulate_positioning_batch)
from .reachability import (
    REACH_REASONS as REACH_REASONS,
    Reachability as Reachability,
    Subgoal as Subgoal,
    max_rotation_ratio as max_rotation_ratio,
    one_tap_reachable as one_tap_reachable,
    two_tap_subgoal as two_tap_subgoal,
)
from .staircase import (
    DirectionalCone as DirectionalCone,
    StaircasePlan as StaircasePlan,
    directional_cone as directional_cone,
    spanning_distance as spanning_distance,
    staircase_distance as staircase_distance,
    staircase_points as staircase_points,
    staircase_two_tap as staircase_two_tap,
)
from .sensitivity import (
    PHYSICAL_PARAMETERS as PHYSICAL_PARAMETERS,
    STRIKER_PARAMETERS as STRIKER_PARAMETERS,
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
    thesis_units as thesis_units,
)

__all__ = ["tap_sensitivity", "TapSensitivity", "nominal_tap", "NominalTap", "offset_tap", "OffsetTap",
           "pose_uncertainty", "PoseUncertainty", "central_impact_sensitivity", "ChainSensitivity", "thesis_units",
           "STRIKER_PARAMETERS", "PHYSICAL_PARAMETERS", "Tap", "make_planner", "planner", "PLANNER_KINDS", "PLANNED_KINDS",
           "REACH_REASONS", "Reachability", "Subgoal", "max_rotation_ratio", "one_tap_reachable", "two_tap_subgoal",
           "PositioningNoise", "PositioningRun", "simulate_positioning", "simulate_positioning_batch",
           "ReachableCone", "reachable_cone",
           "two_tap_region", "local_two_tap_set", "GeneralReachability", "one_tap_reachable_general",
           "DirectionalCone", "StaircasePlan", "directional_cone", "spanning_distance", "staircase_distance",
           "staircase_points", "staircase_two_tap", "StaircasePlanner", "staircase_planner"]
