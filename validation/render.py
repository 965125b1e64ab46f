"""Off-screen pyvista renders: the robot's 3D shape, the solid's deformed mesh, mode shapes.

``pyvista.Plotter(off_screen=True)`` then ``screenshot(path)``; pyvista is imported only
inside the functions.  Geometry comes from the one design and the VP kinematics: the core
is a tube through points sampled along every circular arc, the disks are cylinders at the
disk frames (axis = the frame's tangent), the rods tubes through the hole positions of
the disks they pass, from the base to their terminating disk.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "robot_geometry",
    "render_robot",
    "render_modes",
    "render_solid",
    "render_cases",
    "render_reference",
    "offscreen_backend",
    "magnification_for",
    "nice_length",
]


def offscreen_backend() -> str | None:
    """Choose VTK's EGL render window where there is no display (Linux without ``DISPLAY`` or
    ``WAYLAND_DISPLAY``), unless the user chose one in ``VTK_DEFAULT_OPENGL_WINDOW``.

    Without a display VTK tries the X window first, logs "bad X server connection" (from
    ``vtkXOpenGLRenderWindow``, through vtkLogger: not silenced by
    ``vtkObject.GlobalWarningDisplayOff``) and then falls back to EGL anyway; asking for EGL
    directly draws the same picture without the failed X attempt and its warning.  Returns the
    window class chosen (None: VTK's own choice)."""
    import os
    import sys

    if not sys.platform.startswith("linux") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    return os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def _plotter(**kw):
    """An off-screen pyvista Plotter on a white background, parallel projection (so that the scale
    bar is exact anywhere in the picture)."""
    offscreen_backend()
    import pyvista as pv

    pl = pv.Plotter(off_screen=True, **kw)
    return pl


def nice_length(x: float) -> float:
    """The largest 1-2-5 number not above ``x`` (a scale bar's length)."""
    if not np.isfinite(x) or x <= 0:
        return 1.0
    e = 10 ** np.floor(np.log10(x))
    return float(max(m for m in (1.0, 2.0, 5.0, 10.0) if m * e <= x * (1 + 1e-9)) * e)


def _scale_bar(
    pl,
    points,
    along=(0.0, 0.0, 1.0),
    offset=(-1.0, 0.0, 0.0),
    fraction: float = 0.25,
    gap: float = 0.12,
    label_gap=0.08,
) -> float:
    """A black scale bar (a nice length near ``fraction`` of the extent of ``points``, m) drawn in
    the scene along ``along``, just beside the geometry on the ``offset`` side, labelled in mm;
    returns its length (m).  With parallel projection its length on screen is exact."""
    import pyvista as pv

    P = np.asarray(points, float).reshape(-1, 3)
    ext = float(np.max(np.ptp(P, axis=0))) if len(P) else 0.1
    length = nice_length(fraction * ext)
    a = np.asarray(along, float) / np.linalg.norm(along)
    o = np.asarray(offset, float) / np.linalg.norm(offset)
    far = float(np.max(P @ o)) if len(P) else 0.0
    start = P[np.argmin(P @ a)] if len(P) else np.zeros(3)
    start = start - (start @ o) * o + (far + gap * ext) * o  # beyond the geometry on the offset side
    end = start + length * a
    pl.add_mesh(pv.Tube(pointa=start, pointb=end, radius=0.004 * ext), color="black")
    for q in (start, end):  # end ticks
        pl.add_mesh(pv.Tube(pointa=q - 0.015 * ext * o, pointb=q + 0.015 * ext * o, radius=0.003 * ext), color="black")
    pl.add_point_labels(
        [0.5 * (start + end) + label_gap * ext * o],
        [f"{length * 1e3:g} mm"],
        font_size=14,
        text_color="black",
        shape=None,
        show_points=False,
        always_visible=True,
    )
    return length


def magnification_for(deflection_m: float, length_m: float, visible: float = 0.05, target: float = 0.15) -> float:
    """1 when ``deflection_m`` is at least ``visible`` x ``length_m``; else the smallest 1-2-5
    factor that draws it at least ``target`` x ``length_m`` (a 4.7 mm sag on a 240 mm robot: x 10)."""
    if not (deflection_m > 0) or deflection_m >= visible * length_m:
        return 1.0
    need = target * length_m / deflection_m
    return next(float(m * 10**e) for e in range(0, 9) for m in (1, 2, 5) if m * 10**e >= need)


def robot_geometry(design, beta, gamma, samples_per_arc: int = 6) -> dict:
    """Core polyline, disk frames and rod polylines (m) from the VP coordinates (one arc per spacing)."""
    from vp_model.kinematics import chain_kinematics

    S = len(beta)
    L = np.asarray(design.disk_spacings_m, float)
    q = np.column_stack([beta, gamma])
    # sample each arc: sub-arcs of the same curvature compose exactly
    n = samples_per_arc
    qf = np.repeat(q, n, axis=0)
    kin = chain_kinematics(qf, np.repeat(L / n, n))
    core = np.vstack([[0.0, 0.0, 0.0], kin.p])
    disk_idx = np.arange(1, S + 1) * n - 1
    R = kin.R[disk_idx]
    p = kin.p[disk_idx]
    rods = []
    for rod in design.rods:
        r = np.array(rod.hole_local_m)
        pts = [r.copy()]
        for k in range(rod.termination_disk):
            pts.append(p[k] + R[k] @ r)
        rods.append((rod.name, np.array(pts)))
    return {"core": core, "disk_centres": p, "disk_R": R, "rods": rods}


def _add_robot(pl, design, geom, color="lightsteelblue", opacity=1.0):
    import pyvista as pv

    core = pv.Spline(geom["core"], max(200, len(geom["core"]) * 4)).tube(
        radius=design.segments[0].core.diameter_m / 2 * 1.5
    )
    pl.add_mesh(core, color="dimgray", opacity=opacity)
    seg_of = design.disk_segment
    for k, (c, R) in enumerate(zip(geom["disk_centres"], geom["disk_R"])):
        disk = design.segments[seg_of[k]].disk
        if disk is None:
            continue
        cyl = pv.Cylinder(center=c, direction=R[:, 2], radius=disk.radius_m, height=disk.thickness_m, resolution=48)
        pl.add_mesh(cyl, color=color, opacity=opacity)
    for i, (_name, pts) in enumerate(geom["rods"]):
        if len(pts) < 2:
            continue
        tube = pv.lines_from_points(pts).tube(radius=design.segments[0].rod.diameter_m / 2 * 1.5)
        pl.add_mesh(
            tube,
            color=ROD_COLOURS[i % 6],
            opacity=opacity,
        )


def _camera(pl, zoom: float = 1.3):
    pl.view_vector((0.30, 0.42, -0.07), viewup=(1.0, 0.0, 0.0))
    pl.enable_parallel_projection()
    pl.reset_camera()
    pl.camera.zoom(zoom)


ROD_COLOURS = ["firebrick", "darkorange", "goldenrod", "seagreen", "royalblue", "purple"]


def _deflection_m(geom) -> float:
    """Largest distance of the core from the straight (undeformed) axis, the base's z axis (m)."""
    return float(np.max(np.linalg.norm(np.asarray(geom["core"])[:, :2], axis=1)))


def _shape(design, beta, gamma, magnification=None):
    """(geometry, magnification, text): the shape, drawn with curvatures x ``magnification``
    (default :func:`magnification_for` its deflection), and the words that say so."""
    g1 = robot_geometry(design, beta, gamma)
    d = _deflection_m(g1)
    length = float(np.sum(design.disk_spacings_m))
    k = magnification_for(d, length) if magnification is None else float(magnification)
    if k == 1.0:
        return g1, k, f"true scale (deflection x 1), largest deflection {d * 1e3:.1f} mm"
    gk = robot_geometry(design, np.asarray(beta) * k, np.asarray(gamma) * k)
    return (
        gk,
        k,
        f"deflection magnified: curvatures x {k:g}; largest deflection {d * 1e3:.1f} mm, drawn as "
        f"{_deflection_m(gk) * 1e3:.0f} mm",
    )


def render_robot(design, beta, gamma, path, title: str = "", window=(900, 700), magnification=None) -> str:
    """One static VP shape (3D): core, disks, rods; a scale bar (mm) and the magnification stated
    (curvatures scaled so that a small deflection shows: :func:`magnification_for`)."""
    import pyvista as pv

    geom, _k, how = _shape(design, beta, gamma, magnification)
    pl = _plotter(window_size=list(window))
    pl.set_background("white")
    _add_robot(pl, design, geom)
    pl.add_mesh(pv.Plane(center=(0, 0, 0), direction=(0, 0, 1), i_size=0.06, j_size=0.06), color="tan", opacity=0.6)
    _scale_bar(pl, geom["core"])
    pl.add_text(f"{title}\n{how}", font_size=10, color="black")
    pl.add_axes(color="black")
    _camera(pl)
    pl.screenshot(str(path))
    pl.close()
    return str(path)


def render_cases(design, shapes: dict, path, window=None, cols: int = 3) -> str:
    """Several static VP shapes side by side: ``shapes`` = {label: (beta, gamma)}; each panel with
    a scale bar (mm) and its magnification stated; a spare panel of the grid holds the key."""
    n = len(shapes)
    rows = int(np.ceil((n + 1) / cols)) if n % cols else n // cols
    if window is None:  # panels of 500 x 320 px
        window = (500 * cols, 320 * rows)
    # reset_camera frames the bounding sphere; a robot about as long as that sphere's diameter
    # fills 90 % of a panel's width at zoom = 0.9 x the panel's aspect ratio
    zoom = float(np.clip(0.9 * (window[0] / cols) / (window[1] / rows), 0.8, 2.2))
    pl = _plotter(shape=(rows, cols), window_size=list(window), border=False)
    for i, (lab, (b, g)) in enumerate(shapes.items()):
        pl.subplot(i // cols, i % cols)
        pl.set_background("white")
        geom, _k, how = _shape(design, b, g)
        _add_robot(pl, design, geom)
        _scale_bar(pl, geom["core"])
        pl.add_text(f"{lab}\n{how.replace('; ', chr(10))}", font_size=10, color="black")
        _camera(pl, zoom)  # a long, thin robot: fill the panel's width (parallel projection)
    if n < rows * cols:  # the first spare panel: what the colours are
        pl.subplot(n // cols, n % cols)
        pl.set_background("white")
        key = "\n".join(f"{ROD_COLOURS[i % 6]}: rod {r.name}" for i, r in enumerate(design.rods))
        pl.add_text(
            "VP static shapes (disk centres through the\nkinematics); core dark grey, disks light blue\n\n"
            + key
            + "\n\nscale bar: black, in mm (parallel projection)",
            font_size=10,
            color="black",
            position="upper_left",
        )
    pl.screenshot(str(path))
    pl.close()
    return str(path)


def render_modes(
    design, modes: dict, path, amplitude: float = 0.12, window_width: int = 1500, row_px: int = 330
) -> str:
    """Mode shapes of several models, one row each: ``modes`` = {label: (f_hz, shape (n_disks, 3))}
    or {label: (f_hz, shape, mode type)}.

    Side view of the bending plane (parallel projection), framed tightly: undeformed axis in grey,
    the mode (disk centres + shape normalised so the largest disk displacement is drawn as
    ``amplitude`` x the length: mode amplitudes are arbitrary) as a tube coloured by the
    normalised displacement (colourbar), the disks as spheres, a scale bar (mm), and per row the
    model, the frequency and the mode type."""
    import pyvista as pv

    z = np.concatenate([[0.0], np.asarray(design.disk_arc_lengths_m)])
    length = float(z[-1])
    base = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    n = max(1, len(modes))
    window = (window_width, row_px * n)
    pl = _plotter(shape=(n, 1), window_size=list(window), border=False)
    amp = amplitude * length
    for i, (lab, spec) in enumerate(modes.items()):
        f, shape = spec[0], spec[1]
        kind = spec[2] if len(spec) > 2 else "mode"
        pl.subplot(i, 0)
        pl.set_background("white")
        sh = np.vstack([[0, 0, 0], np.asarray(shape, float)])
        peak = float(np.max(np.linalg.norm(sh, axis=1))) or 1.0
        sh = sh / peak
        if sh[-1, 0] < 0:  # same sign everywhere: tip up
            sh = -sh
        pts = base + amp * sh
        pl.add_mesh(pv.lines_from_points(base).tube(radius=0.6e-3), color="lightgray")
        line = pv.Spline(pts, 120)
        s_line = np.linspace(0, 1, line.n_points)
        line["displacement / largest (-)"] = np.interp(s_line, np.linspace(0, 1, len(sh)), np.linalg.norm(sh, axis=1))
        pl.add_mesh(
            line.tube(radius=1.2e-3),
            scalars="displacement / largest (-)",
            cmap="viridis",
            clim=(0.0, 1.0),
            show_scalar_bar=i == n - 1,
            scalar_bar_args={
                "title": "displacement / largest (-)",
                "color": "black",
                "vertical": True,
                "position_x": 0.9,
                "position_y": 0.1,
                "height": 0.8,
                "width": 0.04,
                "title_font_size": 14,
                "label_font_size": 12,
                "n_labels": 3,
                "fmt": "%.1f",
            },
        )
        for p in pts[1:]:
            pl.add_mesh(pv.Sphere(radius=2.5e-3, center=p), color="steelblue")
        _scale_bar(pl, np.vstack([base, pts]), fraction=0.2, gap=0.05, label_gap=0.035)
        pl.add_text(f"{lab}: f = {f:.3f} Hz, {kind}", font_size=10, color="black", position="upper_left")
        if i == 0:
            pl.add_text(
                f"mode amplitude arbitrary: largest disk displacement drawn as {amp * 1e3:.0f} mm",
                font_size=9,
                color="black",
                position="upper_right",
            )
        pl.view_vector((0.0, 1.0, 0.0), viewup=(1.0, 0.0, 0.0))
        pl.enable_parallel_projection()
        # tight framing: the content's box (axis, mode, scale bar) in the panel's aspect
        allp = np.vstack([base, pts])
        zc, xc = 0.5 * (allp[:, 2].min() + allp[:, 2].max()), 0.5 * (allp[:, 0].min() + allp[:, 0].max() - 0.1 * length)
        half_h = max(0.5 * (np.ptp(allp[:, 0]) + 0.1 * length) * 1.5, 0.5 * 1.25 * length / (window[0] / row_px))
        pl.camera.focal_point = (xc, 0.0, zc)
        pl.camera.position = (xc, 1.0, zc)  # from +y: z (base to tip) to the right, x up
        pl.camera.up = (1.0, 0.0, 0.0)
        pl.camera.parallel_scale = half_h
    pl.screenshot(str(path))
    pl.close()
    return str(path)


def render_solid(vtu_path, path, field: str = "displacement_m", scale: float = 10.0, window=(1000, 700)) -> str:
    """The solid model's deformed mesh (warped by ``scale`` x displacement), coloured by the
    displacement magnitude (colourbar in mm), a scale bar (mm) and the magnification stated."""
    import pyvista as pv

    mesh = pv.read(str(vtu_path))
    if field not in mesh.point_data:
        raise KeyError(f"{vtu_path} has no point field {field!r} (has {list(mesh.point_data)})")
    # words, not "|u|": VTK's text renderer drops the bars (the label read "u (mm)")
    name = "displacement magnitude (mm)"
    mesh[name] = np.linalg.norm(mesh.point_data[field], axis=1) * 1e3
    warped = mesh.warp_by_vector(field, factor=scale)
    pl = _plotter(window_size=list(window))
    pl.set_background("white")
    pl.add_mesh(warped, scalars=name, cmap="viridis", scalar_bar_args={"color": "black", "title": name})
    _scale_bar(pl, np.asarray(warped.points))
    umax = float(np.max(mesh[name]))
    pl.add_text(
        f"solid model under gravity, zero actuation: displacement magnified x {scale:g}\n"
        f"largest displacement {umax:.2f} mm (drawn as {scale * umax:.0f} mm)",
        font_size=11,
        color="black",
    )
    _camera(pl)
    pl.screenshot(str(path))
    pl.close()
    return str(path)


def render_reference(
    design,
    disk_positions_m,
    disk_R,
    backbones: dict,
    contact_forces_n: dict | None,
    path,
    title: str = "",
    force_scale_m_per_n: float | None = None,
    window=(1000, 760),
) -> str:
    """A reference (rods model) shape: every backbone as a tube through its own polyline
    ``backbones`` {name: (n, 3) m}, disks at ``disk_positions_m`` with rotations ``disk_R``
    (n_disks, 3, 3), and the contact forces on the rods (N, ``contact_forces_n`` {rod: (n, 3)},
    row k at global disk k+1) as arrows at the hole points, length ``force_scale_m_per_n``
    per newton (default: the largest hole force drawn as 40 mm)."""
    import pyvista as pv

    P = np.asarray(disk_positions_m, float)
    R = np.asarray(disk_R, float)
    pl = _plotter(window_size=list(window))
    pl.set_background("white")
    colours = ["firebrick", "darkorange", "goldenrod", "seagreen", "royalblue", "purple"]
    for i, (name, pts) in enumerate(backbones.items()):
        pts = np.asarray(pts, float)
        if len(pts) < 2:
            continue
        wire = design.segments[0].core if name == "core" else design.rod(name).wire
        color = "dimgray" if name == "core" else colours[(i - 1) % 6]
        pl.add_mesh(pv.lines_from_points(pts).tube(radius=wire.diameter_m / 2 * 1.5), color=color)
    seg_of = design.disk_segment
    for k in range(P.shape[0]):
        disk = design.segments[seg_of[k]].disk
        if disk is not None:
            pl.add_mesh(
                pv.Cylinder(
                    center=P[k], direction=R[k][:, 2], radius=disk.radius_m, height=disk.thickness_m, resolution=48
                ),
                color="lightsteelblue",
                opacity=0.25,
            )
    if contact_forces_n:
        # hole contact forces (every row but the last: the last is the end-disk clamp reaction,
        # about T along the rod, which would dwarf them)
        holes = {rod: np.asarray(F, float)[:-1] for rod, F in contact_forces_n.items()}
        fmax = max((float(np.max(np.linalg.norm(F, axis=1))) for F in holes.values() if F.size), default=0.0)
        scale = force_scale_m_per_n or (0.04 / fmax if fmax > 0 else 0.0)
        arrows = []
        for rod, F in holes.items():
            h = np.array(design.rod(rod).hole_local_m)
            for k, f in enumerate(F):
                if np.linalg.norm(f) > 1e-9 * max(fmax, 1e-300):
                    arrows.append(
                        pv.Arrow(
                            start=P[k] + R[k] @ h,
                            direction=f,
                            scale=float(np.linalg.norm(f) * scale),
                            tip_radius=0.15,
                            shaft_radius=0.05,
                        )
                    )
        if arrows:
            pl.add_mesh(pv.merge(arrows), color="crimson")
        pl.add_text(
            f"{title}, true scale (deflection x 1)\nhole contact forces on the rods (arrows): largest "
            f"{fmax:.2f} N = 40 mm (end-disk reactions not drawn); scale bar in mm",
            font_size=9,
            color="black",
        )
    else:
        pl.add_text(f"{title}, true scale (deflection x 1); scale bar in mm", font_size=9, color="black")
    pl.add_mesh(pv.Plane(center=(0, 0, 0), direction=(0, 0, 1), i_size=0.06, j_size=0.06), color="tan", opacity=0.6)
    _scale_bar(pl, np.vstack([np.asarray(v, float) for v in backbones.values()]))
    pl.add_axes(color="black")
    pl.view_vector((0.25, 1.0, 0.15), viewup=(1.0, 0.0, 0.0))  # across the bending plane x0-z0
    pl.enable_parallel_projection()
    pl.reset_camera()
    pl.camera.zoom(1.25)
    pl.screenshot(str(path))
    pl.close()
    return str(path)
