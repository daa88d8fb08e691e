"""Tap planning and closed-loop positioning (layer 4; thesis Ch. 4 and 7, the device
limits of Ch. 5).  Planners compose the public physics (:func:`tapjax.tap`,
:func:`tapjax.solve_slide`, :func:`tapjax.strike_for_twist`,
:func:`tapjax.directed_ratio_set`) and may import only from ``_core``, ``_geometry``,
``_sliding``, ``_impact`` and ``_tap``.

So far: the sensitivity of a tap (section 7.3.2) -- :func:`tap_sensitivity` (the Jacobian
of a tap's final pose with respect to the striker's offset, angle and speed and to the
physical parameters, by ``jacfwd`` through the whole tap), :func:`nominal_tap` and
:func:`offset_tap` (the strike for a wanted displacement, and the tap of a displaced
striker), :func:`pose_uncertainty` (covariance propagation and error ellipses) and
:func:`central_impact_sensitivity` (the thesis's hand-assembled chain, Eqs. 7.10-7.22)."""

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
           "STRIKER_PARAMETERS", "PHYSICAL_PARAMETERS"]
