"""Figures (matplotlib, Agg backend): data in, PNG out."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

from ..files import save_figure  # noqa: E402
from ..lengths.constraints import DESCRIPTIONS, FAMILIES  # noqa: E402
from ..model import camera as cam_model  # noqa: E402
from ..model.kinematics import base_points, posture  # noqa: E402

_COLOURS = ["#f2f2f2", "#7f7f7f", "#b2b2b2", "#d62728", "#ff7f0e", "#e7ba52", "#9467bd",
            "#17becf"]


def workspace_map(fmap, params, design, verification, path, title=""):
    """Fig. 4 of the paper: feasibility by limiting constraint, singular curves,
    the rectangle, the robot at the rectangle centre, the camera footprint."""
    l0, l1, l2, pose = design
    fig, ax = plt.subplots(figsize=(9, 6.2))
    code = fmap.first_failure + 1  # 0 = feasible
    cmap = ListedColormap(_COLOURS[: len(FAMILIES) + 1])
    ext = [fmap.xs[0], fmap.xs[-1], fmap.ys[0], fmap.ys[-1]]
    ax.imshow(code, origin="lower", extent=ext, cmap=cmap, vmin=-0.5,
              vmax=len(FAMILIES) + 0.5, interpolation="nearest", aspect="equal")
    X, Y = np.meshgrid(fmap.xs, fmap.ys)
    with np.errstate(all="ignore"):
        ax.contour(X, Y, np.nan_to_num(fmap.sin_xi, nan=0.0), levels=[0.0], colors="k",
                   linewidths=1.0, linestyles="--")
    handles = [Rectangle((0, 0), 1, 1, color=_COLOURS[0], label="all constraints hold")]
    handles += [Rectangle((0, 0), 1, 1, color=_COLOURS[k + 1], label=f"{f}: {DESCRIPTIONS[f]}")
                for k, f in enumerate(FAMILIES)]
    rect = verification.get("rectangle") or verification.get("rectangle_at_largest_scale")
    if rect:
        ax.add_patch(Rectangle((rect["x_min"], rect["y_min"]), rect["x_max"] - rect["x_min"],
                               rect["y_max"] - rect["y_min"], fill=False, ec="#2ca02c", lw=2.2))
        handles.append(Rectangle((0, 0), 1, 1, fill=False, ec="#2ca02c", lw=2.2,
                                 label="regular workspace" if verification.get("rectangle")
                                 else f"largest (scale {verification['largest_scale']:.3f})"))
        cx, cy = 0.5 * (rect["x_min"] + rect["x_max"]), 0.5 * (rect["y_min"] + rect["y_max"])
        p = posture(np.array(cx), np.array(cy), l0, l1, l2, params.working_mode)
        a1, a2 = base_points(l0)
        for ax_, bx, by in ((a1, p.b1x, p.b1y), (a2, p.b2x, p.b2y)):
            ax.plot([ax_, bx], [0, by], "-", color="#8c564b", lw=5, solid_capstyle="round")
            ax.plot([bx, cx], [by, cy], "-", color="#bcbd22", lw=params.distal_radius * 2 * 60,
                    alpha=0.6, solid_capstyle="butt")
        ax.plot([a1, a2], [0, 0], "ks", ms=6)
        ax.plot([cx], [cy], "o", color="k", ms=5)
    intr = params.intrinsics
    corners = [(0, 0), (intr.width_px, 0), (intr.width_px, intr.height_px), (0, intr.height_px)]
    poly = [cam_model.backproject(pose, intr, u, v)[:2] for u, v in corners]
    ax.add_patch(Polygon(poly, closed=True, fill=False, ec="#1f77b4", lw=1.5, ls=":"))
    handles.append(Rectangle((0, 0), 1, 1, fill=False, ec="#1f77b4", ls=":",
                             label="camera field on the plane"))
    ax.add_patch(Circle((float(pose.xc), float(pose.yc)), 0.01, color="#1f77b4"))
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_xlabel("x0 [m]")
    ax.set_ylabel("y0 [m]")
    ax.set_title(title or "Regular dexterous workspace")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    save_figure(fig, path)
    plt.close(fig)
    return path


def link_shapes(mesh, shapes, path, title="Optimised proximal link"):
    """Fig. 7 of the paper: per k, the part (0/1) beside its outline over the blueprint.

    ``shapes``: (k, blueprint densities) or (k, blueprint, part 0/1, outline polylines in mm).
    """
    with_parts = all(len(s) == 4 for s in shapes)
    cols = 2 if with_parts else 1
    fig, axes = plt.subplots(len(shapes), cols, figsize=(7.5 * cols, 1.6 * len(shapes) + 0.4),
                             squeeze=False)
    ext = [mesh.x0 * 1e3, (mesh.x0 + mesh.nx * mesh.h) * 1e3, mesh.y0 * 1e3,
           (mesh.y0 + mesh.ny * mesh.h) * 1e3]
    for row, shape in zip(axes, shapes):
        k, rho = shape[0], shape[1]
        k = k if isinstance(k, str) else f"k = {k:g}"
        if with_parts:
            row[0].imshow(mesh.to_image(shape[2], fill=0.0), origin="lower", cmap="gray_r",
                          vmin=0, vmax=1, extent=ext, interpolation="nearest")
            row[0].set_title(f"{k}: the part (0.5 level set)", fontsize=9)
        density_ax = row[-1]
        density_ax.imshow(mesh.to_image(rho, fill=0.0), origin="lower", cmap="gray_r", vmin=0,
                          vmax=1, extent=ext, interpolation="nearest")
        if with_parts:
            for line in shape[3]:
                density_ax.plot(line[:, 0], line[:, 1], "-", color="#d62728", lw=0.7)
            density_ax.set_title(f"{k}: blueprint densities and the outline", fontsize=9)
        else:
            density_ax.set_title(k, fontsize=9)
        for ax in row:
            ax.set_ylabel("y [mm]", fontsize=8)
            ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("x [mm] (A at 0, B at l1)", fontsize=8)
    fig.suptitle(title, fontsize=10, y=1.0)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def zz1r_versus_k(ks, series, path, paper_ratio=2.0):
    """zz1R against k; ``series``: {label: values} (e.g. the design the objective measures
    and the part as cut), or one list of values."""
    if not isinstance(series, dict):
        series = {"this library": series}
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for (label, values), marker in zip(series.items(), "os^v"):
        ax.plot(ks, values, marker + "-", label=label)
    first = next(iter(series.values()))
    ax.set_xlabel("k")
    ax.set_ylabel("zz1R [kg m^2]")
    ax.set_title(f"zz1R(k); ratio k=5/k=2: {first[-1] / first[0]:.3f} (paper ~{paper_ratio:g})",
                 fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    save_figure(fig, path)
    plt.close(fig)
    return path


def zz1_versus_k_per_thickness(ks, tables, path):
    """zz1 of the part against k, one line per candidate thickness.

    ``tables``: per k, the result's ``thickness`` record (``chosen_m`` and ``candidates``:
    rows with ``thickness_m``, ``zz1_part_kgm2``, ``satisfied``).  Filled markers: the part
    meets every requirement; open: it misses one; a ring: the thickness kept."""
    fig, ax = plt.subplots(figsize=(5.4, 3.6))
    thicknesses = sorted({row["thickness_m"] for tab in tables for row in tab["candidates"]})
    for th, marker in zip(thicknesses, "os^vDP*X"):
        rows = [next((r for r in tab["candidates"] if r["thickness_m"] == th), None)
                for tab in tables]
        pts = [(k, r) for k, r in zip(ks, rows) if r is not None and
               r["zz1_part_kgm2"] is not None]
        line, = ax.plot([k for k, _ in pts], [r["zz1_part_kgm2"] for _, r in pts], "-",
                        label=f"{th * 1e3:g} mm")
        for k, r in pts:
            ax.plot(k, r["zz1_part_kgm2"], marker, color=line.get_color(),
                    mfc=line.get_color() if r["satisfied"] else "white")
    for k, tab in zip(ks, tables):
        kept = next(r for r in tab["candidates"] if r["thickness_m"] == tab["chosen_m"])
        if kept["zz1_part_kgm2"] is not None:
            ax.plot(k, kept["zz1_part_kgm2"], "o", ms=13, mfc="none", mec="k")
    ax.set_xlabel("k")
    ax.set_ylabel("zz1 of the part [kg m^2]")
    ax.set_title("the part per thickness (open: misses a requirement; ring: kept)",
                 fontsize=9)
    ax.legend(fontsize=7, title="thickness", title_fontsize=7)
    ax.grid(alpha=0.3)
    save_figure(fig, path)
    plt.close(fig)
    return path


def sag_maps(panels, limit_m, path):
    """The vertical sag |w_C| (nominal moduli) over the workspace, one panel per part:
    ``panels`` = [(label, x (nx,), y (ny,), |w| (ny, nx) in m)], the limit as a contour."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(6.4, 1.9 * len(panels) + 0.4),
                             squeeze=False)
    top = max(float(np.max(w)) for _, _, _, w in panels)
    levels = np.linspace(0.0, max(top, limit_m) * 1e3, 21)
    for ax, (label, x, y, w) in zip(axes[:, 0], panels):
        cs = ax.contourf(x * 1e3, y * 1e3, w * 1e3, levels=levels, cmap="viridis")
        if np.max(w) >= limit_m:
            ax.contour(x * 1e3, y * 1e3, w * 1e3, levels=[limit_m * 1e3], colors="red")
        worst = np.unravel_index(np.argmax(w), w.shape)
        ax.plot(x[worst[1]] * 1e3, y[worst[0]] * 1e3, "r+", ms=9)
        ax.set_title(f"{label}: max {np.max(w) * 1e3:.3f} mm (nominal; limit "
                     f"{limit_m * 1e3:g} mm on E + k sigma)", fontsize=8)
        ax.set_aspect("equal")
        ax.set_ylabel("y [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
        fig.colorbar(cs, ax=ax, label="|w_C| [mm]", shrink=0.9)
    axes[-1, 0].set_xlabel("x [mm]", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def mc_histogram(worst, u_max, path, title="", p_fail=None):
    """The distribution of the worst deflection, u_max, and (for a probability design) the
    (1 - p_fail) quantile of the sample: at or left of u_max when the target is met."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.hist(worst * 1e3, bins=120, color="#8c564b", alpha=0.8)
    ax.axvline(u_max * 1e3, color="r", lw=1.5, label=f"u_max = {u_max * 1e3:.2f} mm")
    if p_fail is not None:
        q = float(np.quantile(worst, 1.0 - p_fail))
        ax.axvline(q * 1e3, color="k", lw=1.0, ls="--",
                   label=f"(1 - p_fail) quantile, p_fail = {p_fail:g}: {q * 1e3:.4f} mm")
        ax.set_yscale("log")
    frac = np.mean(worst > u_max)
    ax.set_xlabel("worst in-plane deflection over the workspace [mm]")
    ax.set_ylabel("robots")
    ax.set_title(f"Monte Carlo {title}: {100 * frac:.3f} % above u_max", fontsize=9)
    ax.legend(fontsize=8)
    save_figure(fig, path)
    plt.close(fig)
    return path


def zz1r_versus_probability(routes, path):
    """zz1R against the checked failure fraction, one series per route.

    ``routes``: {name: [(fraction, (lo, hi), zz1R[, label]), ...]} (Wilson 95 % intervals).
    A design with no failure seen is drawn at its upper bound with a "<" marker.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for (name, points), marker, colour in zip(routes.items(), "os^v", plt.cm.tab10.colors):
        seen = sorted(p for p in points if p[0] > 0)
        if seen:
            f = np.array([p[0] for p in seen])
            lo = np.array([p[1][0] for p in seen])
            hi = np.array([p[1][1] for p in seen])
            ax.errorbar(f, [p[2] for p in seen], xerr=[f - lo, hi - f], fmt=marker, capsize=2,
                        color=colour, label=name)
        zero = [p for p in points if p[0] <= 0]
        if zero:
            ax.plot([p[1][1] for p in zero], [p[2] for p in zero], "<", color=colour,
                    label=f"{name}: no failure seen (at the 95 % upper bound)")
        for p in points:
            if len(p) > 3:
                ax.annotate(p[3], (max(p[0], p[1][1] if p[0] <= 0 else p[0]), p[2]),
                            fontsize=6, xytext=(3, 2), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_xlabel("failure fraction checked by Monte Carlo (95 % interval)")
    ax.set_ylabel("zz1R [kg m^2]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)
    return path
