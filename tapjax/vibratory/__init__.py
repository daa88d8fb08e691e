"""Vibratory manipulation (layer 4; thesis Ch. 8): repeated impacts from a striker that
follows a periodic motion.

* :mod:`.one_d` -- the exact event-driven 1-D tapping simulator (and the bouncing ball);
* :mod:`.bouncing` -- return maps (high-bounce and exact), (n,1) fixed points, their
  stability and the stable tapping band (section 8.1.3);
* :mod:`.limiting` -- the limiting cases: 1-D intermittent tapping (Eqs. 8.1-8.4) and the
  2-D limiting cases of Table 8.1 for axisymmetric bodies (sections 8.2-8.4);
* :mod:`.planar` -- repeated identical 2-D taps and their net centre of rotation;
* :mod:`.tapping_batch` -- batches of 1-D simulations with lane refilling.

It may import only from the layers below it (``_core``, ``_geometry``, ``_sliding``,
``_impact``, ``_tap``).
"""

from .one_d import (
    StrikerMotion as StrikerMotion,
    TappingResult as TappingResult,
    drift_velocity as drift_velocity,
    simulate_bouncing as simulate_bouncing,
    simulate_tapping as simulate_tapping,
)
from .bouncing import (
    FixedPoint as FixedPoint,
    TappingBand as TappingBand,
    continuous_tapping_speed as continuous_tapping_speed,
    exact_map as exact_map,
    fixed_point as fixed_point,
    holmes_map as holmes_map,
    periodicity as periodicity,
    return_map_jacobian as return_map_jacobian,
    stable_tapping_band as stable_tapping_band,
)
from .limiting import (
    IntermittentTapping as IntermittentTapping,
    LimitingCases as LimitingCases,
    intermittent_tapping as intermittent_tapping,
    limiting_cases as limiting_cases,
    net_cor_distance as net_cor_distance,
)
from .planar import (
    RepeatedTaps as RepeatedTaps,
    repeated_taps as repeated_taps,
)
from .tapping_batch import simulate_tapping_batch as simulate_tapping_batch
