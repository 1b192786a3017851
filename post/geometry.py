"""Exact volumes of spheres cut by spheres, boxes and vertical cylinders.

All functions are vectorised over spheres and work in any consistent
length unit (volumes come out in that unit cubed).

Sphere-box and sphere-cylinder volumes integrate the exact cross-section
area (closed-form circle-rectangle or circle-circle area) over z. The
cross-section is piecewise smooth; its kinks (where the section circle
starts to cross an edge, a corner, or the cylinder wall) are at known
heights, so the z range is split there. On each piece the integrand has
only square-root type end singularities, which the smoothstep
substitution x = a + (b - a)(3u^2 - 2u^3) makes analytic, so plain
Gauss-Legendre converges fast: with 48 nodes per piece the relative
error is ~1e-13 for boxes and ~1e-11 for cylinders in random tests. The
integration variable is the polar angle, so the sphere's poles are not
singular either.
"""
from __future__ import annotations

import numpy as np

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(48)
# Smoothstep substitution on [0, 1]: s(u) = 3u^2 - 2u^3, ds/du = 6u(1 - u).
_U = 0.5 * (_NODES + 1.0)
_S = 3 * _U**2 - 2 * _U**3
_DS = 0.5 * _WEIGHTS * 6 * _U * (1 - _U)


def sphere_volume(radius):
    """Volume of spheres, same shape as ``radius``."""
    return 4.0 / 3.0 * np.pi * np.asarray(radius, dtype=float) ** 3


def lens_volume(r1, r2, d):
    """Exact intersection volume of two spheres.

    Parameters
    ----------
    r1, r2 : array_like
        Radii, broadcastable against each other and ``d``.
    d : array_like
        Centre distance.

    Returns
    -------
    numpy.ndarray
        ``0`` for separated spheres, the smaller sphere's volume when one
        contains the other, else the lens volume
        ``pi (r1 + r2 - d)^2 (d^2 + 2 d (r1 + r2) - 3 (r1 - r2)^2) / (12 d)``.
    """
    r1, r2, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (r1, r2, d)))
    out = np.zeros(d.shape)
    inner = d <= np.abs(r1 - r2)
    out[inner] = sphere_volume(np.minimum(r1, r2)[inner])
    cut = ~inner & (d < r1 + r2)
    a, b, e = r1[cut], r2[cut], d[cut]
    out[cut] = np.pi * (a + b - e) ** 2 * (e**2 + 2 * e * (a + b) - 3 * (a - b) ** 2) / (12 * e)
    return out


def cap_volume(radius, height):
    """Volume of a spherical cap of the given height (0 <= height <= 2 radius)."""
    r, h = np.asarray(radius, dtype=float), np.asarray(height, dtype=float)
    return np.pi * h**2 * (3 * r - h) / 3


def _segment_area(c, rho):
    """Area of the disc of radius ``rho`` (centre 0) with x >= c."""
    t = np.clip(c / np.where(rho > 0, rho, 1.0), -1.0, 1.0)
    return rho**2 * (np.arccos(t) - t * np.sqrt(1.0 - t**2))


def _corner_area(a, b, rho):
    """Area of the disc (centre 0, radius ``rho``) with x >= a and y >= b, any signs."""
    def first_quadrant(p, q):
        # p, q >= 0: integral of (sqrt(rho^2 - x^2) - q) from p to sqrt(rho^2 - q^2).
        inside = p**2 + q**2 < rho**2
        safe_rho = np.where(rho > 0, rho, 1.0)
        xq = np.sqrt(np.maximum(rho**2 - q**2, 0.0))

        def primitive(x):
            t = np.clip(x / safe_rho, -1.0, 1.0)
            return 0.5 * (x * np.sqrt(np.maximum(rho**2 - x**2, 0.0)) + rho**2 * np.arcsin(t))

        return np.where(inside, primitive(xq) - primitive(p) - q * (xq - p), 0.0)

    # Negative offsets reduce to the first quadrant by reflection.
    pa, pb = np.abs(a), np.abs(b)
    f = first_quadrant(pa, pb)
    return np.select(
        [(a >= 0) & (b >= 0), (a < 0) & (b >= 0), (a >= 0) & (b < 0)],
        [f, _segment_area(b, rho) - f, _segment_area(a, rho) - f],
        _segment_area(b, rho) - _segment_area(pa, rho) + f,
    )


def circle_rectangle_area(rho, x0, x1, y0, y1):
    """Exact area of a disc (centre 0, radius ``rho``) inside [x0, x1] x [y0, y1].

    All arguments broadcast; offsets are relative to the disc centre.
    """
    return (_corner_area(x0, y0, rho) - _corner_area(x1, y0, rho)
            - _corner_area(x0, y1, rho) + _corner_area(x1, y1, rho))


def circle_circle_area(r1, r2, d):
    """Exact intersection area of two discs with radii ``r1``, ``r2`` at distance ``d``."""
    r1, r2, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (r1, r2, d)))
    small = np.minimum(r1, r2)
    safe_d = np.where(d > 0, d, 1.0)
    safe1, safe2 = np.where(r1 > 0, r1, 1.0), np.where(r2 > 0, r2, 1.0)
    c1 = np.clip((d**2 + r1**2 - r2**2) / (2 * safe_d * safe1), -1, 1)
    c2 = np.clip((d**2 + r2**2 - r1**2) / (2 * safe_d * safe2), -1, 1)
    kite = np.sqrt(np.maximum((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2), 0))
    lens = r1**2 * np.arccos(c1) + r2**2 * np.arccos(c2) - 0.5 * kite
    return np.where(d >= r1 + r2, 0.0, np.where(d <= np.abs(r1 - r2), np.pi * small**2, lens))


def _integrate_sections(area, zc, r, zlo, zhi, kink_rho):
    """Integrate section areas of spheres over z in [zlo, zhi], split at kinks.

    The integral runs over the polar angle theta (z = zc + r sin theta),
    in which the section radius r cos theta is analytic even at the poles.

    Parameters
    ----------
    area : callable
        ``area(rho, k)`` gives the section areas for section radii ``rho``
        of shape (n, m, q) of the spheres ``k`` (index array, shape (n, 1, 1)).
    zc, r : numpy.ndarray, shape (n,)
        Sphere centre heights and radii.
    zlo, zhi : float
        Integration limits.
    kink_rho : numpy.ndarray, shape (n, k)
        Section radii at which the area is not smooth; NaN entries ignored.
    """
    lo = np.arcsin(np.clip((zlo - zc) / r, -1.0, 1.0))
    hi = np.arcsin(np.clip((zhi - zc) / r, -1.0, 1.0))
    theta = np.arccos(np.clip(kink_rho / r[:, None], 0.0, 1.0))
    kinks = np.concatenate([-theta, theta], axis=1)
    kinks = np.where(np.isnan(kinks), lo[:, None], kinks)
    edges = np.sort(np.clip(np.concatenate([lo[:, None], kinks, hi[:, None]], axis=1),
                            lo[:, None], hi[:, None]), axis=1)
    a, b = edges[:, :-1], edges[:, 1:]
    t = a[..., None] + (b - a)[..., None] * _S
    rho = r[:, None, None] * np.cos(t)
    k = np.arange(len(zc))[:, None, None]
    return np.einsum("nmq,nmq,q,nm->n", area(rho, k), rho, _DS, b - a)


def sphere_box_volume(centres, radii, bounds):
    """Exact volume of each sphere inside an axis-aligned box.

    Parameters
    ----------
    centres : array_like, shape (n, 3)
        Sphere centres.
    radii : array_like, shape (n,)
        Sphere radii.
    bounds : array_like, shape (6,) or (3, 2)
        ``(xlo, xhi, ylo, yhi, zlo, zhi)``.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Volume of each sphere inside the box.
    """
    c = np.atleast_2d(np.asarray(centres, dtype=float))
    r = np.asarray(radii, dtype=float).reshape(-1)
    lo, hi = np.asarray(bounds, dtype=float).reshape(3, 2).T
    # Signed distance of the centre to each of the six faces, positive inside.
    depth = np.concatenate([c - lo, hi - c], axis=1)
    crossed = np.abs(depth) < r[:, None]
    outside = np.any(depth <= -r[:, None], axis=1)
    out = np.where(outside, 0.0, sphere_volume(r))
    # A sphere cut by one face only is a cap; only edge and corner cases need quadrature.
    single = ~outside & (crossed.sum(axis=1) == 1)
    h = r[single] + np.where(crossed[single], depth[single], 0.0).sum(axis=1)
    out[single] = cap_volume(r[single], h)
    cut = ~outside & (crossed.sum(axis=1) > 1)
    if not cut.any():
        return out
    cc, rc = c[cut], r[cut]
    dx0, dx1 = lo[0] - cc[:, 0], hi[0] - cc[:, 0]
    dy0, dy1 = lo[1] - cc[:, 1], hi[1] - cc[:, 1]
    edge = np.stack([dx0, dx1, dy0, dy1], axis=1)
    corner = np.sqrt(np.stack([dx0**2 + dy0**2, dx0**2 + dy1**2, dx1**2 + dy0**2, dx1**2 + dy1**2], axis=1))
    kinks = np.concatenate([np.abs(edge), corner], axis=1)
    kinks = np.where(kinks < rc[:, None], kinks, np.nan)

    def area(rho, k):
        return circle_rectangle_area(rho, dx0[k], dx1[k], dy0[k], dy1[k])

    out[cut] = _integrate_sections(area, cc[:, 2], rc, lo[2], hi[2], kinks)
    return out


def sphere_cylinder_volume(centres, radii, axis_xy, cylinder_radius, zlo, zhi):
    """Exact volume of each sphere inside a vertical cylinder.

    Parameters
    ----------
    centres : array_like, shape (n, 3)
        Sphere centres.
    radii : array_like, shape (n,)
        Sphere radii.
    axis_xy : (float, float)
        x, y of the cylinder axis (parallel to z).
    cylinder_radius : float
        Cylinder radius.
    zlo, zhi : float
        End planes of the cylinder.

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    c = np.atleast_2d(np.asarray(centres, dtype=float))
    r = np.asarray(radii, dtype=float).reshape(-1)
    d = np.hypot(c[:, 0] - axis_xy[0], c[:, 1] - axis_xy[1])
    below, above = c[:, 2] - zlo, zhi - c[:, 2]
    outside = (d - r >= cylinder_radius) | (below <= -r) | (above <= -r)
    wall = np.abs(cylinder_radius - d) < r
    ends = (np.abs(below) < r).astype(int) + (np.abs(above) < r)
    out = np.where(outside, 0.0, sphere_volume(r))
    # Cut by one end plane only: a cap; the curved wall needs quadrature.
    single = ~outside & ~wall & (ends == 1)
    h = r + np.where(np.abs(below) < r, below, above)
    out[single] = cap_volume(r[single], h[single])
    cut = ~outside & (wall | (ends == 2))
    if not cut.any():
        return out
    dc, rc = d[cut], r[cut]
    kinks = np.stack([np.abs(cylinder_radius - dc), cylinder_radius + dc], axis=1)
    kinks = np.where(kinks < rc[:, None], kinks, np.nan)

    def area(rho, k):
        return circle_circle_area(rho, cylinder_radius, dc[k])

    out[cut] = _integrate_sections(area, c[cut, 2], rc, zlo, zhi, kinks)
    return out
