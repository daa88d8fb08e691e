"""Tap planning and closed-loop positioning (layer 4; thesis Ch. 4 and the device limits
of Ch. 5).  Empty until the planning issue fills it: planners compose the public physics
(:func:`tapjax.tap`, :func:`tapjax.solve_slide`, :func:`tapjax.strike_for_twist`,
:func:`tapjax.directed_ratio_set`) and may import only from ``_core``, ``_geometry``,
``_sliding``, ``_impact`` and ``_tap``."""
