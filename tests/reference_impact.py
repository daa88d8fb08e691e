"""Independent reference for one frictional collision: trace the impulse path piece by piece.

Written without the closed-form classification of ``tapjax._impact`` (no Pd/Pq, no
mode table): the path is advanced in exact rational arithmetic (``fractions.Fraction``)
from event to event -- sliding until the sliding velocity reaches zero, then sticking or
sliding back (decided from the friction cone at that instant), the end of compression
(C = 0), and termination (Poisson: normal impulse (1 + e) times its value at maximum
compression; Newton: C = -e C0).
"""

from __future__ import annotations

from fractions import Fraction

MODE_CODES = {"sliding": 0, "R-sticking": 1, "C-sticking": 2, "R-reversed sliding": 3, "C-reversed sliding": 4}


def _sign(x):
    return (x > 0) - (x < 0)


def trace_impulse(B1, B2, B3, C0, S0, mu, e, law="poisson", max_segments=10):
    B1, B2, B3, C0, S0, mu, e = (Fraction(float(v)) for v in (B1, B2, B3, C0, S0, mu, e))
    Px = Py = Fraction(0)
    S, C = S0, C0
    Py_comp = None  # normal impulse at maximum compression
    stopped_in = None  # "C" or "R": phase in which sliding first stopped
    after_stop = None  # "sticking" or "reversed"
    if S0 == 0:  # classified as in the thesis, with the sliding sign s = +1
        if abs(B3) <= mu * B1:
            stopped_in, after_stop = "C", "sticking"
        elif B3 > 0:
            stopped_in, after_stop = "C", "reversed"
    for _ in range(max_segments):
        # --- direction of travel in impulse space: dPx = k dPy
        if S != 0:
            k = -_sign(S) * mu
            sliding = True
        elif abs(B3) <= mu * B1:  # sticking is inside the friction cone
            k = B3 / B1
            sliding = False
        else:  # must slide; pick the direction consistent with Coulomb friction
            k = None
            for sig in (1, -1):
                dS = B1 * (-sig * mu) - B3
                if _sign(dS) == sig:
                    k = -sig * mu
            assert k is not None
            sliding = True
        dS = B1 * k - B3
        dC = B2 - B3 * k
        # --- events (increments of Py > 0)
        events = []
        if sliding and S != 0 and _sign(dS) == -_sign(S):
            events.append((-S / dS, "stop"))
        if Py_comp is None:
            assert dC > 0 or S != 0, "compression must be able to end"
            if dC > 0:
                events.append((-C / dC, "max_compression"))
        if law == "poisson":
            if Py_comp is not None:
                events.append(((1 + e) * Py_comp - Py, "end"))
        else:
            if dC > 0:
                events.append(((-e * C0 - C) / dC, "end"))
        events = [(d, name) for d, name in events if d >= 0]
        d, name = min(events, key=lambda t: t[0])
        Py += d
        Px += k * d
        S = S0 + B1 * Px - B3 * Py
        C = C0 - B3 * Px + B2 * Py
        if name == "stop":
            S = Fraction(0)
            if stopped_in is None:
                stopped_in = "R" if Py_comp is not None else "C"
                after_stop = "sticking" if abs(B3) <= mu * B1 else "reversed"
        elif name == "max_compression":
            C = Fraction(0)
            Py_comp = Py
        elif name == "end":
            break
    if stopped_in is None:
        mode = "sliding"
    elif after_stop == "sticking":
        mode = f"{stopped_in}-sticking"
    else:
        mode = f"{stopped_in}-reversed sliding"
    return float(Px), float(Py), MODE_CODES[mode]
