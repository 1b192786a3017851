"""PNG figures in the style of the study: cumulative strain curves, porosity
and displacement maps on a vertical section, contact-force roses.

Inputs are arrays/DataFrames in SI units (m, Pa, N); axes are drawn in mm.
Every function writes ``path`` and returns it.

This is the one place that selects matplotlib's off-screen backend and the
one way figures are written (:func:`save`): every module that draws imports
``plt`` and ``save`` from here.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

MM = 1e3
_AXIS = {"x": 0, "y": 1, "z": 2}
#: Perceptually uniform maps (equal steps of value look like equal steps of colour, and read in grey);
#: jet's bright bands invent gradients that are not in the data.
SEQUENTIAL_CMAP = "viridis"
ROSE_COLOUR = "#3b6ea5"


DPI = 150


def save(fig, path) -> Path:
    """Write ``fig`` as PNG to ``path`` (parents made) at :data:`DPI`, close it, return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def cumulative_strain(series: Mapping[str, pd.DataFrame], path, title: str | None = None,
                      percent: bool = True) -> Path:
    """Cumulative plastic strain versus number of cycles, one line per series.

    Parameters
    ----------
    series : mapping of label to DataFrame
        Each with columns ``N`` and ``plastic_strain`` (as returned by
        :func:`post.macro.cycle_strains`).
    percent : bool
        Plot strain in percent.
    """
    fig, ax = plt.subplots(figsize=(6, 4))
    scale = 100 if percent else 1
    markers = "osd^v<>p*h"
    for k, (label, table) in enumerate(series.items()):
        n = len(table)
        ax.plot(table["N"], scale * table["plastic_strain"], marker=markers[k % len(markers)],
                markevery=max(n // 10, 1), markersize=5, linewidth=1.6, label=label)
    ax.set_xlabel("Number of loading cycles N")
    ax.set_ylabel("Cumulative plastic strain εp" + (" (%)" if percent else ""))
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    if title:
        ax.set_title(title)
    return save(fig, path)


def porosity_map(horizontal_m, vertical_m, porosity, path, probe_radius_m: float | None = None,
                 title: str | None = None, vmin: float | None = None, vmax: float | None = None,
                 horizontal_label: str = "x") -> Path:
    """Colour map of local porosity on a vertical section.

    Parameters
    ----------
    horizontal_m, vertical_m : array_like, shape (nh,), (nv,)
        Probe grid coordinates (see :func:`post.macro.section_grid`).
    porosity : array_like, shape (nv * nh,) or (nv, nh)
        Local porosity per probe, vertical axis slowest.
    probe_radius_m : float, optional
        Draw the measurement circles.
    vmin, vmax : float, optional
        Colour range; fix it to compare several maps.
    """
    h, v = np.asarray(horizontal_m) * MM, np.asarray(vertical_m) * MM
    values = np.asarray(porosity, dtype=float).reshape(len(v), len(h))
    fig, ax = plt.subplots(figsize=(3.2 + 2.4 * np.ptp(h) / max(np.ptp(v), 1e-9), 6))
    levels = np.linspace(vmin if vmin is not None else np.nanmin(values),
                         vmax if vmax is not None else np.nanmax(values), 15)
    if len(h) > 1 and len(v) > 1 and levels[-1] > levels[0]:
        filled = ax.contourf(h, v, values, levels=levels, cmap=SEQUENTIAL_CMAP, extend="both")
    else:
        filled = ax.pcolormesh(h, v, values, cmap=SEQUENTIAL_CMAP, vmin=levels[0], vmax=levels[-1], shading="nearest")
    if probe_radius_m:
        hh, vv = np.meshgrid(h, v)
        circles = [Circle((a, b), probe_radius_m * MM) for a, b in zip(hh.ravel(), vv.ravel())]
        ax.add_collection(PatchCollection(circles, facecolor="none", edgecolor="k", linewidth=0.4, alpha=0.5))
    ax.set_aspect("equal")
    ax.set_xlabel(f"{horizontal_label} (mm)")
    ax.set_ylabel("z (mm)")
    fig.colorbar(filled, ax=ax, label="Porosity", shrink=0.85, format="%.2f")
    if title:
        ax.set_title(title)
    return save(fig, path)


def displacement_map(displacements: pd.DataFrame, path, plane: str = "xz", offset_m: float | None = None,
                     slab_m: float | None = None, title: str | None = None, vmax_m: float | None = None,
                     arrows: bool = True) -> Path:
    """Particle displacement on a vertical section.

    Particles whose centres lie within ``slab_m / 2`` of the section are
    drawn as discs coloured by displacement magnitude, with in-plane
    displacement arrows.

    Parameters
    ----------
    displacements : pandas.DataFrame
        From :func:`post.fabric.displacements` plus a ``radius`` column
        (optional, else all discs get the median spacing).
    plane : {"xz", "yz"}
    offset_m : float, optional
        Section position along the normal axis; default the middle.
    slab_m : float, optional
        Slab thickness; default one mean diameter (or 10 % of the extent).
    vmax_m : float, optional
        Upper end of the colour scale in metres.
    """
    horizontal, normal = plane[0], {"xz": "y", "yz": "x"}[plane]
    d = displacements
    n_coord = d[normal].to_numpy()
    offset = np.median(n_coord) if offset_m is None else offset_m
    radius = d["radius"].to_numpy() if "radius" in d else None
    slab = slab_m or (2 * radius.mean() if radius is not None else 0.1 * np.ptp(n_coord))
    sel = d[np.abs(n_coord - offset) <= slab / 2]
    h, v = sel[horizontal].to_numpy() * MM, sel["z"].to_numpy() * MM
    mag = sel["displacement"].to_numpy() * MM
    fig, ax = plt.subplots(figsize=(4.5 + 3 * np.ptp(h) / max(np.ptp(v), 1e-9), 6))
    r = sel["radius"].to_numpy() * MM if radius is not None else np.full(len(sel), 0.5 * slab * MM / 4)
    discs = PatchCollection([Circle((a, b), c) for a, b, c in zip(h, v, r)], cmap=SEQUENTIAL_CMAP,
                            edgecolor="none")
    discs.set_array(mag)
    discs.set_clim(0, vmax_m * MM if vmax_m else (np.percentile(mag, 99) if len(mag) else 1))
    ax.add_collection(discs)
    if arrows and len(sel):
        # The 95th-percentile displacement is drawn one diameter long; longer
        # arrows (rattlers) are capped so they do not cross the whole section.
        arrow = np.column_stack([sel["d" + horizontal], sel["dz"]]) * MM
        arrow *= 2 * np.median(r) / max(np.percentile(mag, 95), 1e-15)
        length = np.linalg.norm(arrow, axis=1)
        cap = 3 * np.median(r)
        arrow *= np.minimum(1.0, cap / np.maximum(length, 1e-300))[:, None]
        ax.quiver(h, v, arrow[:, 0], arrow[:, 1], color="k", angles="xy", scale_units="xy", scale=1,
                  width=0.0025, alpha=0.75)
    ax.set_xlim(h.min() - r.max(), h.max() + r.max())
    ax.set_ylim(v.min() - r.max(), v.max() + r.max())
    ax.set_aspect("equal")
    ax.set_xlabel(f"{horizontal} (mm)")
    ax.set_ylabel("z (mm)")
    fig.colorbar(discs, ax=ax, label="Displacement (mm)", shrink=0.85)
    if title:
        ax.set_title(title)
    return save(fig, path)


def contact_rose(edges, values, path, title: str | None = None, label: str = "Mean normal force (N)",
                 plane: str = "xz") -> Path:
    """Polar rose of a contact statistic per orientation sector.

    Parameters
    ----------
    edges : array_like, shape (bins + 1,)
        Sector edges in radians (from :func:`post.fabric.orientation_rose`),
        0 along the plane's horizontal axis, pi/2 vertical.
    values : array_like, shape (bins,)
        Value per sector (count fraction, force share or mean force).
    """
    edges = np.asarray(edges, dtype=float)
    values = np.asarray(values, dtype=float)
    fig = plt.figure(figsize=(5.2, 5))
    ax = fig.add_subplot(projection="polar")
    top = values.max() if values.size and values.max() > 0 else 1.0
    # the bar length alone carries the value (one encoding), read on labelled radial ticks
    ax.bar(edges[:-1], values, width=np.diff(edges), align="edge", color=ROSE_COLOUR, edgecolor="k", linewidth=0.4)
    ax.set_theta_zero_location("E")
    ax.set_xticks(np.deg2rad([0, 90, 180, 270]))
    ax.set_xticklabels([f"+{plane[0]}", f"+{plane[1]}", f"−{plane[0]}", f"−{plane[1]}"])
    ax.set_ylim(0, top)
    ax.set_yticks(rose_ticks(top))
    ax.set_rlabel_position(67.5)
    ax.tick_params(axis="y", labelsize=7)
    ax.text(np.deg2rad(67.5), 1.18 * top, label, ha="center", va="bottom", fontsize=8)
    if title:
        ax.set_title(title, pad=14)
    return save(fig, path)


def model_passing(diameter_mm, mass_percent) -> tuple[np.ndarray, np.ndarray]:
    """The model's sieve curve: percent passing at each class diameter (classes sorted, cumulative mass).

    Parameters
    ----------
    diameter_mm, mass_percent : array_like, shape (k,)
        The model's size classes: one diameter each, their shares of the solid mass (summing to 100).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray), shapes (k,)
        Diameters ascending, mm, and the percent of the mass at or below each.
    """
    d, m = np.asarray(diameter_mm, dtype=float), np.asarray(mass_percent, dtype=float)
    order = np.argsort(d, kind="stable")
    return d[order], np.cumsum(m[order])


def grading_curve(target: Mapping, diameter_mm, mass_percent, coarse_graining: float, path,
                  title: str | None = None) -> Path:
    """The model's grading against the curve it was drawn from, percent passing on a log size axis.

    Parameters
    ----------
    target : mapping
        ``size_mm`` and ``percent_passing`` of the target sieve curve.
    diameter_mm, mass_percent : array_like, shape (k,)
        The model's size classes (as modelled, i.e. coarse-grained).
    coarse_graining : float
        The factor the sizes were scaled up by; above 1 the classes are also drawn scaled back.
    """
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.semilogx(target["size_mm"], target["percent_passing"], "k-", lw=1.6, label="target curve (the case's)")
    d, passing = model_passing(diameter_mm, mass_percent)
    ax.step(d, passing, "o-", where="post", color="tab:blue", ms=5, label="model classes, as modelled")
    if coarse_graining > 1.0 + 1e-9:
        ax.step(d / coarse_graining, passing, "s--", where="post", color="tab:orange", ms=4,
                label=f"model classes / {coarse_graining:.3g} (coarse-graining)")
    ax.set_ylim(0, 100)
    ax.set_xlabel("Particle size (mm, log)")
    ax.set_ylabel("Percent passing by mass (%)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(frameon=False, fontsize=8)
    if title:
        ax.set_title(title)
    return save(fig, path)


def rose_ticks(top: float) -> np.ndarray:
    """Radial tick values for a rose whose longest bar is ``top`` (> 0): multiples up to ``top`` of
    the largest round step (1, 2, 2.5 or 5 x 10^k) no larger than ``top / 2``.

    So there are always 2 to 5 ticks (round steps differ by at most 2.5x).
    """
    half = top / 2 * (1 + 1e-12)
    magnitude = 10.0 ** np.floor(np.log10(half))
    step = max(m * magnitude for m in (1, 2, 2.5, 5) if m * magnitude <= half)
    return step * np.arange(1, int(np.floor(top / step * (1 + 1e-12))) + 1)
