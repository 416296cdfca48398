"""Central finite differences shared by the tests (the independent check of every closed form).

- :func:`jacobian`: d f / d x (f of any output shape), one central difference per coordinate;
- :func:`directional`: (f(x + h v) - f(x - h v)) / 2h, the derivative along v;
- :func:`second_directional`: the second derivative of f along a curve x(s);
- :func:`se3_directional`: derivative of f(q) along a body twist on SE(3) (Pinocchio
  ``integrate``), for functions of a free-flyer configuration.

``wrap=True`` wraps the difference of angle-valued outputs to (-pi, pi] first.
"""

from __future__ import annotations

import numpy as np


def _diff(plus, minus, wrap: bool):
    d = np.asarray(plus, dtype=float) - np.asarray(minus, dtype=float)
    return (d + np.pi) % (2.0 * np.pi) - np.pi if wrap else d


def directional(f, x, v, h: float = 1e-6, wrap: bool = False):
    """Central difference of ``f`` at ``x`` along ``v``: ``(f(x + h v) - f(x - h v)) / 2h``."""
    x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
    return _diff(f(x + h * v), f(x - h * v), wrap) / (2.0 * h)


def jacobian(f, x, h: float = 1e-6, wrap: bool = False):
    """Central-difference Jacobian, shape ``f(x).shape + x.shape`` (x a vector)."""
    x = np.asarray(x, dtype=float)
    cols = [directional(f, x, e, h, wrap) for e in np.eye(x.size)]
    return np.stack(cols, axis=-1)


def second_directional(f, curve, h: float = 1e-4):
    """``(f(curve(h)) - 2 f(curve(0)) + f(curve(-h))) / h^2``: d^2 f(curve(s)) / ds^2 at 0."""
    values = [np.asarray(f(curve(s)), dtype=float) for s in (-h, 0.0, h)]
    return (values[2] - 2.0 * values[1] + values[0]) / h**2


def se3_directional(f, model, q, v_body, h: float = 1e-6):
    """Derivative of ``f(q)`` along the body twist ``v_body`` (6,) on the free-flyer
    configuration manifold: ``(f(q + h v) - f(q - h v)) / 2h`` with ``+`` the Pinocchio
    exponential map (``pinocchio.integrate``)."""
    import pinocchio as pin

    v = np.asarray(v_body, dtype=float)
    return _diff(f(pin.integrate(model, q, h * v)), f(pin.integrate(model, q, -h * v)), False) / (
        2.0 * h
    )
