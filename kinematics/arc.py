"""Circle geometry for MOVEC (shared by the checker and the trajectory generator): the arc through start, via and end, traversed in that order.

Degenerate input is returned as an `ArcProblem` value (not raised) so the checker can name the
fault and show the numbers. The tests are scale-aware, because an absolute threshold rejects
millimetre circles (moveit2#2374):

* coincident: two points closer than ``COINCIDENT_REL * scale + COINCIDENT_ABS`` where
  ``scale = max(longest side, largest |coordinate vector|)`` (the second term is what floating
  point can resolve at that distance from the origin). ``COINCIDENT_REL = 1e-9``,
  ``COINCIDENT_ABS = 1e-12`` m.
* colinear: ``2 * area / longest_side**2`` (the triangle's height over its longest side, a pure
  number, 0 for a straight line) below ``COLINEAR_REL = 1e-9``. A 2 mm circle passes easily; a
  1 km straight triple with 0.1 µm of noise is colinear. A colinear triple's would-be radius is
  reported (``inf`` if exactly straight).

A triple with start close to end (but not coincident) is a valid near-full circle; the linter
decides whether a sweep near 2π is wanted (Pilz issue #70).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

COINCIDENT_REL = 1e-9
COINCIDENT_ABS = 1e-12  # metres
COLINEAR_REL = 1e-9

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ArcProblem:
    """Why no arc exists through the three points, with the numbers to show the user."""

    kind: Literal["coincident", "colinear"]
    points: tuple[str, ...]  # e.g. ("start", "end") for coincident; all three for colinear
    distance: float  # the smallest distance between two of the points (m)
    colinearity: float  # 2*area / longest_side**2 (0 = exactly on a line)
    radius: float  # circumradius the triple would have (m); inf when exactly colinear
    threshold: float  # the threshold that was crossed, in the units of the test above


@dataclass(frozen=True)
class Arc:
    """A circular arc. Point at angle θ: ``center + radius (cos θ u + sin θ v)``; θ runs from 0
    (start) through `via_angle` to `sweep` (end), counter-clockwise about `normal`."""

    center: Vec3
    radius: float
    normal: Vec3
    u: Vec3  # unit, from center towards start
    v: Vec3  # unit, normal × u
    sweep: float  # 0 < sweep < 2π
    via_angle: float  # 0 < via_angle < sweep
    start: Vec3
    via: Vec3
    end: Vec3

    @property
    def length(self) -> float:
        return self.radius * self.sweep

    def point(self, theta: np.ndarray | float) -> np.ndarray:
        """Points (N, 3) at angles `theta`; θ = 0 and θ = sweep return `start` and `end` exactly."""
        th = np.atleast_1d(np.asarray(theta, dtype=float))
        c, u, v = (np.asarray(x) for x in (self.center, self.u, self.v))
        pts = c + self.radius * (np.cos(th)[:, None] * u + np.sin(th)[:, None] * v)
        pts[th == 0.0] = self.start
        pts[th == self.sweep] = self.end
        return pts

    def tangent(self, theta: np.ndarray | float) -> np.ndarray:
        """Unit tangents (N, 3) in the direction of travel."""
        th = np.atleast_1d(np.asarray(theta, dtype=float))
        u, v = np.asarray(self.u), np.asarray(self.v)
        return -np.sin(th)[:, None] * u + np.cos(th)[:, None] * v

    def point_at_length(self, s: np.ndarray | float) -> np.ndarray:
        """Points (N, 3) at arc length `s` (m) from start; s = length gives `end` exactly."""
        s_arr = np.atleast_1d(np.asarray(s, dtype=float))
        th = np.where(s_arr == self.length, self.sweep, s_arr / self.radius)
        return self.point(th)

    def angle_of(self, p: np.ndarray) -> np.ndarray:
        """Angle in [0, 2π) of the projection of points (N, 3) onto the arc's plane."""
        d = np.atleast_2d(np.asarray(p, dtype=float)) - np.asarray(self.center)
        ang = np.arctan2(d @ np.asarray(self.v), d @ np.asarray(self.u))
        return np.mod(ang, 2.0 * math.pi)


def _vec(name: str, p) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name} must be 3 coordinates, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} = {a.tolist()} contains NaN or infinity")
    return a


def arc_through(start, via, end) -> Arc | ArcProblem:
    """The circle through start, via, end traversed in that order, or why there is none."""
    pts = {"start": _vec("start", start), "via": _vec("via", via), "end": _vec("end", end)}
    a, b, c = pts["start"], pts["via"], pts["end"]
    sides = {  # side name -> (length, the two points)
        ("start", "via"): float(np.linalg.norm(b - a)),
        ("via", "end"): float(np.linalg.norm(c - b)),
        ("start", "end"): float(np.linalg.norm(c - a)),
    }
    longest = max(sides.values())
    scale = max(longest, *(float(np.linalg.norm(p)) for p in pts.values()))
    tol = COINCIDENT_REL * scale + COINCIDENT_ABS
    pair, dmin = min(sides.items(), key=lambda kv: kv[1])

    # Cross product from the vertex opposite the longest side (its two edges are the shortest,
    # which keeps the rounding error of the area smallest).
    longest_pair = max(sides, key=lambda side: sides[side])
    apex_name = ({"start", "via", "end"} - set(longest_pair)).pop()
    apex = pts[apex_name]
    e1, e2 = pts[longest_pair[0]] - apex, pts[longest_pair[1]] - apex
    area2 = float(np.linalg.norm(np.cross(e1, e2)))  # 2 * triangle area
    colin = area2 / (longest * longest) if longest > 0.0 else 0.0
    lab, lbc, lca = sides[("start", "via")], sides[("via", "end")], sides[("start", "end")]
    radius_est = lab * lbc * lca / (2.0 * area2) if area2 > 0.0 else math.inf

    if dmin <= tol:
        return ArcProblem("coincident", pair, dmin, colin, radius_est, tol)
    if colin < COLINEAR_REL:
        return ArcProblem("colinear", ("start", "via", "end"), dmin, colin, radius_est, COLINEAR_REL)

    # Circumcentre relative to start: a + (|ac|² (w × ab) + |ab|² (ac × w)) / (2 |w|²), w = ab × ac.
    ab, ac = b - a, c - a
    w = np.cross(ab, ac)
    ww = float(w @ w)
    center = a + (np.cross(w, ab) * float(ac @ ac) + np.cross(ac, w) * float(ab @ ab)) / (2.0 * ww)
    normal = w / math.sqrt(ww)  # start→via→end is counter-clockwise about w
    ra = a - center
    radius = float(np.linalg.norm(ra))
    u = ra - float(ra @ normal) * normal  # remove the rounding-level out-of-plane part
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    v /= np.linalg.norm(v)

    def angle(p: np.ndarray) -> float:
        d = p - center
        return math.atan2(float(d @ v), float(d @ u)) % (2.0 * math.pi)

    via_angle = angle(b)
    sweep = angle(c)
    via_angle = min(via_angle, sweep)  # they can only cross through rounding (via ≈ end)
    return Arc(
        center=_point(center),
        radius=radius,
        normal=_point(normal),
        u=_point(u),
        v=_point(v),
        sweep=sweep,
        via_angle=via_angle,
        start=_point(a),
        via=_point(b),
        end=_point(c),
    )


def _point(a: np.ndarray) -> tuple[float, float, float]:
    return float(a[0]), float(a[1]), float(a[2])
