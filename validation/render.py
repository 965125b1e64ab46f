"""Off-screen pyvista renders: the robot's 3D shape, the solid's deformed mesh, mode shapes.

``pyvista.Plotter(off_screen=True)`` then ``screenshot(path)``; pyvista is imported only
inside the functions.  Geometry comes from the one design and the VP kinematics: the core
is a tube through points sampled along every circular arc, the disks are cylinders at the
disk frames (axis = the frame's tangent), the rods tubes through the hole positions of
the disks they pass, from the base to their terminating disk.
"""

from __future__ import annotations

import numpy as np

__all__ = ["robot_geometry", "render_robot", "render_modes", "render_solid", "render_cases", "render_reference"]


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
            color=["firebrick", "darkorange", "goldenrod", "seagreen", "royalblue", "purple"][i % 6],
            opacity=opacity,
        )


def _camera(pl, zoom: float = 1.3):
    pl.view_vector((0.30, 0.42, -0.07), viewup=(1.0, 0.0, 0.0))
    pl.reset_camera()
    pl.camera.zoom(zoom)


def render_robot(design, beta, gamma, path, title: str = "", window=(900, 700)) -> str:
    """One static VP shape (3D): core, disks, rods."""
    import pyvista as pv

    geom = robot_geometry(design, beta, gamma)
    pl = pv.Plotter(off_screen=True, window_size=list(window))
    pl.set_background("white")
    _add_robot(pl, design, geom)
    pl.add_mesh(pv.Plane(center=(0, 0, 0), direction=(0, 0, 1), i_size=0.06, j_size=0.06), color="tan", opacity=0.6)
    pl.add_text(title, font_size=10, color="black")
    pl.add_axes(color="black")
    _camera(pl)
    pl.screenshot(str(path))
    pl.close()
    return str(path)


def render_cases(design, shapes: dict, path, window=(1500, 900), cols: int = 3) -> str:
    """Several static VP shapes side by side: ``shapes`` = {label: (beta, gamma)}."""
    import pyvista as pv

    n = len(shapes)
    rows = int(np.ceil(n / cols))
    pl = pv.Plotter(off_screen=True, shape=(rows, cols), window_size=list(window), border=False)
    for i, (lab, (b, g)) in enumerate(shapes.items()):
        pl.subplot(i // cols, i % cols)
        pl.set_background("white")
        _add_robot(pl, design, robot_geometry(design, b, g))
        pl.add_text(lab, font_size=9, color="black")
        _camera(pl, 0.9)
    pl.screenshot(str(path))
    pl.close()
    return str(path)


def render_modes(design, modes: dict, path, scale_m: float = 0.04, window=(1800, 560)) -> str:
    """First mode shape of each model side by side: ``modes`` = {label: (f_hz, shape (n_disks, 3))}.

    Undeformed axis in grey, the mode (disk centres + scale x shape) as a tube with the disks
    as spheres, coloured by displacement magnitude.
    """
    import pyvista as pv

    z = np.concatenate([[0.0], np.asarray(design.disk_arc_lengths_m)])
    base = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    n = max(1, len(modes))
    pl = pv.Plotter(off_screen=True, shape=(1, n), window_size=list(window), border=False)
    for i, (lab, (f, shape)) in enumerate(modes.items()):
        pl.subplot(0, i)
        pl.set_background("white")
        sh = np.vstack([[0, 0, 0], np.asarray(shape, float)])
        pts = base + scale_m * sh
        pl.add_mesh(pv.lines_from_points(base).tube(radius=0.6e-3), color="lightgray")
        line = pv.Spline(pts, 120)
        mag = np.linalg.norm(
            np.interp(np.linspace(0, 1, line.n_points), np.linspace(0, 1, len(sh)), np.linalg.norm(sh, axis=1))[
                :, None
            ],
            axis=1,
        )
        line["|u|"] = mag
        pl.add_mesh(line.tube(radius=1.2e-3), scalars="|u|", cmap="viridis", show_scalar_bar=False)
        for p in pts[1:]:
            pl.add_mesh(pv.Sphere(radius=3e-3, center=p), color="steelblue")
        pl.add_text(f"{lab}\nf = {f:.3f} Hz", font_size=9, color="black")
        pl.view_vector((0.0, 1.0, 0.0), viewup=(1.0, 0.0, 0.0))
        pl.reset_camera()
        pl.camera.zoom(0.95)
    pl.screenshot(str(path))
    pl.close()
    return str(path)


def render_solid(vtu_path, path, field: str = "displacement_m", scale: float = 10.0, window=(1000, 700)) -> str:
    """The solid model's deformed mesh (warped by ``scale`` x displacement), coloured by |u|."""
    import pyvista as pv

    mesh = pv.read(str(vtu_path))
    if field not in mesh.point_data:
        raise KeyError(f"{vtu_path} has no point field {field!r} (has {list(mesh.point_data)})")
    mesh["|u| (mm)"] = np.linalg.norm(mesh.point_data[field], axis=1) * 1e3
    warped = mesh.warp_by_vector(field, factor=scale)
    pl = pv.Plotter(off_screen=True, window_size=list(window))
    pl.set_background("white")
    pl.add_mesh(warped, scalars="|u| (mm)", cmap="viridis", scalar_bar_args={"color": "black"})
    pl.add_text(f"solid model under gravity, displacement x {scale:g}", font_size=10, color="black")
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
    pl = pv.Plotter(off_screen=True, window_size=list(window))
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
            f"{title}\nhole contact forces on the rods (arrows): largest {fmax:.2f} N = 40 mm "
            "(end-disk reactions not drawn)",
            font_size=9,
            color="black",
        )
    else:
        pl.add_text(title, font_size=9, color="black")
    pl.add_mesh(pv.Plane(center=(0, 0, 0), direction=(0, 0, 1), i_size=0.06, j_size=0.06), color="tan", opacity=0.6)
    pl.add_axes(color="black")
    pl.view_vector((0.25, 1.0, 0.15), viewup=(1.0, 0.0, 0.0))  # across the bending plane x0-z0
    pl.reset_camera()
    pl.camera.zoom(1.25)
    pl.screenshot(str(path))
    pl.close()
    return str(path)
