"""Foundations (layer 0): the pytree idiom, input validation, safe maths, special
functions, quadrature rules, the Runge-Kutta step, root finders with implicit
differentiation, explicit-Jacobian autodiff for adaptive loops, interpolation and status
codes.  Nothing here knows about bodies or friction."""
