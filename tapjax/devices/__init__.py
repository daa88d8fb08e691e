"""Device models (layer 4; thesis Ch. 5): the tappers and their limits.  Empty until the
planning issue fills it; it may import only from the layers below it."""
