"""Bodies (layer 1): the body protocol, the shapes, their support and boundary geometry.

Each body class knows its mass properties, its friction loads, its support description
and its boundary (:mod:`.body` states the protocol); the physics layers above call those
methods and never dispatch on a body's type.
"""
