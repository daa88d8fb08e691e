"""Vibratory manipulation (layer 4; thesis Ch. 8): repeated impacts with a vibrating
surface.  Empty until the vibratory issue fills it; it builds on :func:`tapjax.collide`
and the contact model, and may import only from the layers below it."""
