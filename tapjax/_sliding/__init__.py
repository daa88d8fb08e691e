"""Sliding (layer 2): the support surface, friction loads, integration of slides to rest,
their derivatives, trajectories, the reduced axisymmetric mechanics and its table, and
inverse sliding."""
