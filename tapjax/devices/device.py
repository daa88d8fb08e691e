r"""Tapping devices (layer 4; thesis Ch. 5 and section 7.1): the striker, the range of
speeds it can deliver, its errors, and what that range means for a body.

A :class:`Device` is the striker (a :class:`tapjax.Striker`) plus the limits and the
error model a planner needs: the striker speed range ``[speed_min, speed_max]`` [m/s]
(the command of a tap is the striker's speed where it nominally touches the body), the
constant deceleration ``k`` of the striker in its bearings (thesis Eqs. 7.17-7.18: it
arrives with ``sqrt(v_s0^2 - 2 k x)`` after an extra travel ``x``), the standard
deviations of the striker's placement [m], angle [rad] and speed (relative), and the
resolution of its placement and angle (0: continuous).

Closed forms, re-derived
------------------------
* A *central* tap of an axisymmetric body (contact on the rim, along the inward
  normal through the centre, no incidence) meets no tangential velocity, so the
  impulse is normal: ``P = (1 + e) v / B2`` with ``B2 = 1/M + 1/m_s`` (Appendix A, rod or
  ball striker), and the body leaves with ``v0 = P / M`` and no spin.  A pure
  translation slides under the constant force ``mu M g`` to ``d = v0^2 / (2 mu g)``.
  :func:`tap_limits` evaluates ``v0`` with :func:`tapjax.strike` (any striker, any
  contact model) and the distance in closed form; ``d`` scales with ``v^2``.
* The wrecking ball (section 5.2.4) released from rest at angle ``a`` from the vertical
  on a thread of length ``L`` reaches the bottom with ``v = sqrt(2 g L (1 - cos a)) = 2
  sqrt(g L) sin(a / 2)`` (:func:`pendulum_speed`).

The thesis's positioning set-up (sections 5.2.5, 6.4, 7.1.1): the second spring-loaded
tapper, a rod of 113.8 g in linear bearings (infinite angular inertia), strikes the
aluminium disk (R = 48 mm, M = 245.5 g, on formica, mu = 0.17, e = 0.86: Table 6.1;
torque scale 3.64: section 6.4.1); for this disk "the second spring-loaded tapping
device can produce a minimum translation of 1.7 mm, and I have set the maximum
translation to 35 mm" (section 7.1.1).  :func:`thesis_device` turns those translations
into the striker speeds of a central tap (:func:`speed_for_translation`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core.pytree import pytree_dataclass, set_fields
from .._core.validation import as_float, concrete, poison, scalar
from .._geometry.axisymmetric import disk
from .._geometry.body import check_body
from .._impact.contact_model import ContactModel
from .._impact.strike import strike
from .._impact.striker import Striker, check_striker
from .._sliding.slide import check_surface
from .._sliding.surface import Surface

__all__ = ["Device", "Calibration", "TapLimits", "ThesisSetup", "calibrate", "pendulum_speed", "tap_limits",
           "speed_for_translation", "thesis_device", "thesis_setup", "check_device", "THESIS_TRANSLATIONS"]

#: The thesis's translation range of a central tap of its aluminium disk [m] (section 7.1.1).
THESIS_TRANSLATIONS = (1.7e-3, 35e-3)


@pytree_dataclass
class Device:
    """A tapping device: the striker and its limits and errors.

    striker : the :class:`tapjax.Striker` (e.g. ``Striker.rod(0.1138)``).
    speed_min, speed_max : the striker speeds it can deliver [m/s], ``0 <= speed_min <
        speed_max``.
    deceleration : the constant ``k`` of thesis Eqs. 7.17-7.18 [m/s^2], ``>= 0``.
    placement_sd : standard deviation of the striker's placement [m], ``>= 0``.
    angle_sd : standard deviation of the striker's angle [rad], ``>= 0``.
    speed_sd : relative standard deviation of its speed, ``>= 0``.
    resolution : ``(position [m], angle [rad])`` steps of its placement and angle,
        ``>= 0`` (0: continuous; :func:`tapjax.simulate_positioning` adds the rounding).
    tip_radius : radius of the striker's ball tip [m], ``>= 0`` (where a displaced
        striker first touches the body, Fig. 7.16; :func:`tapjax.offset_tap`).
    max_incidence : the largest angle of incidence the striker can hit at [rad], in ``(0,
        pi/2]`` (default ``pi/2``: no limit; the thesis's rod tapper "beyond 15 to 20
        degrees ... produces a much smaller impulse", section 5.2.5).

    A registered pytree: every number is a differentiable leaf (the striker's too);
    validated on construction (concrete bad values raise ``ValueError`` naming the
    field; traced out-of-range values become NaN, which the planners flag as
    ``invalid_input``).
    """

    striker: Striker
    speed_min: jax.Array
    speed_max: jax.Array
    deceleration: jax.Array = 0.0
    placement_sd: jax.Array = 0.0
    angle_sd: jax.Array = 0.0
    speed_sd: jax.Array = 0.0
    resolution: jax.Array = (0.0, 0.0)
    tip_radius: jax.Array = 0.0
    max_incidence: jax.Array = 0.5 * np.pi

    def __post_init__(self):
        check_striker(self.striker)
        lo = scalar("speed_min", self.speed_min, low=0.0, strict=False, unit=" m/s")
        hi = scalar("speed_max", self.speed_max, low=0.0, unit=" m/s")
        clo, chi = concrete(lo), concrete(hi)
        if clo is not None and chi is not None and float(clo) >= float(chi):
            raise ValueError(f"speed_max must exceed speed_min, got speed_min={float(clo)} m/s, "
                             f"speed_max={float(chi)} m/s")
        hi = poison(hi, hi > lo)
        res = as_float(self.resolution)
        if res.shape != (2,):
            raise ValueError(f"resolution must have shape (2,) = (position [m], angle [rad]), got {res.shape}")
        cres = concrete(res)
        if cres is not None and (not np.all(np.isfinite(cres)) or np.any(cres < 0)):
            raise ValueError(f"resolution must be finite and >= 0 (0: continuous), got {cres.tolist()}")
        res = poison(res, jnp.all(jnp.isfinite(res) & (res >= 0)))
        inc = scalar("max_incidence", self.max_incidence, low=0.0, unit=" rad")
        cinc = concrete(inc)
        if cinc is not None and float(cinc) > 0.5 * np.pi * (1 + 1e-12):
            raise ValueError(f"max_incidence must lie in (0, pi/2] rad, got {float(cinc)}")
        inc = poison(inc, inc <= 0.5 * np.pi * (1 + 1e-12))
        set_fields(self, speed_min=lo, speed_max=hi,
                   deceleration=scalar("deceleration", self.deceleration, low=0.0, strict=False, unit=" m/s^2"),
                   placement_sd=scalar("placement_sd", self.placement_sd, low=0.0, strict=False, unit=" m"),
                   angle_sd=scalar("angle_sd", self.angle_sd, low=0.0, strict=False, unit=" rad"),
                   speed_sd=scalar("speed_sd", self.speed_sd, low=0.0, strict=False), resolution=res,
                   tip_radius=scalar("tip_radius", self.tip_radius, low=0.0, strict=False, unit=" m"),
                   max_incidence=inc)


def check_device(device):
    if not isinstance(device, Device):
        raise TypeError(f"device must be a tapjax.Device, got {type(device).__name__}")


@pytree_dataclass
class Calibration:
    """A linear calibration ``speed = slope * setting + intercept`` (:func:`calibrate`).

    slope [m/s per setting unit], intercept [m/s], rms : root-mean-square residual of the
    fit [m/s], n : number of points.  :meth:`speed` and :meth:`setting` apply it and its
    inverse (plain ``jax.numpy``: ``jit``/``vmap``/``grad``).
    """

    slope: jax.Array
    intercept: jax.Array
    rms: jax.Array
    n: jax.Array

    def speed(self, setting):
        """The striker speed [m/s] of a setting."""
        return self.slope * as_float(setting) + self.intercept

    def setting(self, speed):
        """The setting that gives ``speed`` [m/s]."""
        return (as_float(speed) - self.intercept) / self.slope


def _samples(name, value):
    arr = as_float(value)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array of samples, got shape {arr.shape}")
    c = concrete(arr)
    if c is not None and not np.all(np.isfinite(c)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    return arr


def calibrate(settings, speeds) -> Calibration:
    """Least-squares line from device ``settings`` (any unit: spring compression, release
    angle, a command) to the measured striker ``speeds`` [m/s].

    ``settings`` and ``speeds``: 1-D arrays of the same length ``>= 2``; the settings must
    not all be equal.  Returns a :class:`Calibration` with the residual RMS [m/s].
    Concrete bad input raises ``ValueError`` naming the argument; differentiable
    (``jacfwd``/``grad``) with respect to both arrays; ``jit``/``vmap`` (traced degenerate
    settings give NaN).
    """
    x, y = _samples("settings", settings), _samples("speeds", speeds)
    if x.shape[0] < 2:
        raise ValueError(f"settings must hold at least 2 samples for a line, got {x.shape[0]}")
    if y.shape != x.shape:
        raise ValueError(f"speeds must have the shape of settings {x.shape}, got {y.shape}")
    cx = concrete(x)
    if cx is not None and np.ptp(cx) == 0:
        raise ValueError("settings must not all be equal (the slope is undetermined)")
    xm, ym = jnp.mean(x), jnp.mean(y)
    dx = x - xm
    var = jnp.sum(dx * dx)
    slope = jnp.sum(dx * (y - ym)) / jnp.where(var > 0, var, jnp.nan)
    intercept = ym - slope * xm
    rms = jnp.sqrt(jnp.mean((y - slope * x - intercept) ** 2))
    return Calibration(slope, intercept, rms, jnp.asarray(x.shape[0]))


def pendulum_speed(length, release_angle, g=9.81):
    """Speed [m/s] of the wrecking ball (thesis section 5.2.4) at the bottom of its swing:
    released from rest at ``release_angle`` [rad, from the vertical, in ``[0, pi]``] on a
    thread of ``length`` [m] (to the ball's centre), ``v = 2 sqrt(g L) sin(a / 2)``
    (energy conservation, no losses).  ``jit``/``vmap``/``grad``; concrete bad input raises
    ``ValueError`` naming the argument (traced: NaN)."""
    L = scalar("length", length, low=0.0, unit=" m")
    a = scalar("release_angle", release_angle, low=0.0, strict=False, unit=" rad")
    ca = concrete(a)
    if ca is not None and float(ca) > np.pi:
        raise ValueError(f"release_angle must lie in [0, pi] rad, got {float(ca)}")
    a = poison(a, a <= jnp.pi)
    g = scalar("g", g, low=0.0, unit=" m/s^2")
    return 2.0 * jnp.sqrt(g * L) * jnp.sin(0.5 * a)


@pytree_dataclass
class TapLimits:
    """What a device's speed range means for a body (:func:`tap_limits`), central taps.

    min_translation, max_translation : slide distance [m] of a central tap at
        ``speed_min`` and ``speed_max``; translation_per_speed2 : ``d / v^2`` [s^2/m] (the
        distance of a central tap at ``v`` is this times ``v^2``); v0_per_speed : the
        body's initial speed per striker speed (``(1 + e) / (M B2)``).
    """

    min_translation: jax.Array
    max_translation: jax.Array
    translation_per_speed2: jax.Array
    v0_per_speed: jax.Array


def _central_gain(body, surface, striker, contact_model):
    """``(v0 / v, d / v^2)`` of a central tap (module docstring)."""
    check_body(body)
    check_surface(surface)
    check_striker(striker)
    if not isinstance(contact_model, ContactModel):
        raise TypeError(f"contact_model must be a tapjax.ContactModel, got {type(contact_model).__name__}")
    if not body.is_axisymmetric:
        raise ValueError("tap limits are the central taps of an axisymmetric body (disk, ring, annulus); got "
                         f"{type(body).__name__}")
    R = body.boundary_radius
    hit = strike(body, striker, contact=jnp.stack([-R, jnp.zeros_like(R)]), normal=jnp.array([1.0, 0.0], R.dtype),
                 speed=jnp.ones_like(R), incidence=jnp.zeros_like(R), contact_model=contact_model)
    v0 = jnp.sqrt(jnp.sum(hit.twist[:2] ** 2))
    return v0, v0 * v0 / (2.0 * surface.mu * surface.g)


def tap_limits(device, body, surface, contact_model) -> TapLimits:
    """Smallest and largest translation [m] of a *central* tap of the axisymmetric
    ``body`` by ``device`` (at ``speed_min`` and ``speed_max``): ``d = v0^2 / (2 mu g)``
    with ``v0`` from :func:`tapjax.strike` (module docstring; checked against
    :func:`tapjax.tap` in the tests).  A constant restitution is assumed (with a power
    law ``e(v)`` the scaling with ``v^2`` does not hold).  ``jit``/``vmap``/``jacfwd``
    with respect to every leaf; disks, rings and annuli (else ``ValueError``).
    """
    check_device(device)
    gain, d2 = _central_gain(body, surface, device.striker, contact_model)
    return TapLimits(d2 * device.speed_min**2, d2 * device.speed_max**2, d2, gain)


def speed_for_translation(body, surface, striker, contact_model, translation):
    """The striker speed [m/s] of the central tap that slides the axisymmetric ``body``
    ``translation`` [m] (the inverse of :func:`tap_limits`; ``jit``/``vmap``/``grad``)."""
    d = as_float(translation)
    cd = concrete(d)
    if cd is not None and (not np.all(np.isfinite(cd)) or np.any(cd < 0)):
        raise ValueError(f"translation must be finite and >= 0 m, got {cd.tolist()}")
    _, d2 = _central_gain(body, surface, striker, contact_model)
    return jnp.sqrt(d / d2)


@pytree_dataclass
class ThesisSetup:
    """The thesis's positioning set-up (:func:`thesis_setup`): ``body`` (the aluminium
    disk), ``surface`` (formica), ``contact_model`` (rod tip on aluminium) and
    ``device`` (the second spring-loaded tapper)."""

    body: object
    surface: Surface
    contact_model: ContactModel
    device: Device


def thesis_setup(mu_r=0.5) -> ThesisSetup:
    """The aluminium-disk positioning set-up of thesis section 7.1 (sources in the module
    docstring).  ``mu_r`` (striker-disk friction) is not printed; 0.5 keeps the nominal
    impacts sticking, the thesis's assumed mode (Eqs. 7.17-7.18).  The device is
    :func:`thesis_device` for this disk."""
    body = disk(0.048, 0.2455)
    surface = Surface(0.17, torque_scale=3.64)
    model = ContactModel(mu_r, 0.86)
    return ThesisSetup(body, surface, model, _device_for(body, surface, model))


def _device_for(body, surface, model, **errors):
    rod = Striker.rod(0.1138)
    lo, hi = (speed_for_translation(body, surface, rod, model, d) for d in THESIS_TRANSLATIONS)
    errors.setdefault("tip_radius", 0.0055)
    return Device(rod, lo, hi, **errors)


def thesis_device(*, deceleration=0.0, placement_sd=0.0, angle_sd=0.0, speed_sd=0.0, resolution=(0.0, 0.0),
                  tip_radius=0.0055, max_incidence=0.5 * np.pi) -> Device:
    """The second spring-loaded tapper (section 5.2.5: a rod of 113.8 g in linear
    bearings, :meth:`tapjax.Striker.rod`) with the speed range whose central taps slide
    the thesis's aluminium disk 1.7 mm to 35 mm (section 7.1.1; :func:`thesis_setup`'s
    body, surface and contact model).  The thesis prints neither the deceleration ``k``
    nor the device's error statistics (its vision system locates the disk to 0.5-1.0 mm,
    section 7.1.1): they default to 0 and can be given.  The tip is a ball of 5.5 mm
    radius (Fig. 5.6's 11 mm diameter; what the printed ratio of the j and beta columns of
    Eq. 7.23 gives).  The rod's usable incidence, 15 to 20 degrees (section 5.2.5), is
    *not* imposed by default (``max_incidence=pi/2``): with the rigid-body impact model
    of tapjax a 15 degree limit narrows the one-tap rotation to about a fifth of the
    friction cone's, and the thesis's 10 mm / 10 degree task then needs more than two
    taps (the thesis's own cone came from an impact fitted to data, section 7.3.2)."""
    s = thesis_setup()
    return _device_for(s.body, s.surface, s.contact_model, deceleration=deceleration, placement_sd=placement_sd,
                       angle_sd=angle_sd, speed_sd=speed_sd, resolution=resolution, tip_radius=tip_radius,
                       max_incidence=max_incidence)
