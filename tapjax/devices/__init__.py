"""Device models (layer 4; thesis Ch. 5 and section 7.1): the tappers, their speed
limits and errors (:class:`Device`), speed calibration (:func:`calibrate`), the wrecking
ball's speed (:func:`pendulum_speed`), the translation range of a device on a body
(:func:`tap_limits`) and the thesis's positioning set-up (:func:`thesis_device`,
:func:`thesis_setup`) and the double impacts of a free striker (:func:`double_impact`).  It may import only from the layers below it."""

from .device import (
    THESIS_TRANSLATIONS as THESIS_TRANSLATIONS,
    Calibration as Calibration,
    Device as Device,
    TapLimits as TapLimits,
    ThesisSetup as ThesisSetup,
    calibrate as calibrate,
    pendulum_speed as pendulum_speed,
    speed_for_translation as speed_for_translation,
    tap_limits as tap_limits,
    thesis_device as thesis_device,
    thesis_setup as thesis_setup,
)
from .double_impact import DoubleImpact as DoubleImpact, double_impact as double_impact

__all__ = ["Device", "Calibration", "TapLimits", "ThesisSetup", "calibrate", "pendulum_speed", "tap_limits",
           "speed_for_translation", "thesis_device", "thesis_setup", "THESIS_TRANSLATIONS", "DoubleImpact",
           "double_impact"]
