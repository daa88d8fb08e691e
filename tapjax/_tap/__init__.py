"""A tap (layer 3): a strike followed by a slide, composed frame-explicitly."""
