"""Contact mechanics between the vehicle and the panel (and the tank's walls), with penalty forces.

The panel (``vehicles/config/panel.yaml``, frame P: x into the panel, y right, z down) carries three
funnels: cones on axes parallel to P x through ``centres_yz_m``, opening towards -x with ``mouth_radius_m``
at the panel face ``x = mouth_x_m``, narrowing linearly to ``throat_radius_m`` at the seat ``depth_m``
further in. The vehicle carries three probes (``vehicles/config/layout.yaml`` ``probes_tip_m``, radius
``probe_radius_m``), one per funnel in the same order, and a few hull points on its bow
(``tank.yaml`` ``contact.hull_points_m``). This is the funnel-based passive accommodation of the paper
(Palomeras et al., IROS 2014, sec. II): pushed forward, a probe that enters a mouth slides along the cone
wall to the throat, absorbing lateral errors up to about the mouth radius.

Contacts, each a spring-damper acting only while penetrating and only pushing (``f = k d + c d_dot``,
clamped at zero; the seat and face use ``damping_ns_per_m``, a good fraction of critical damping for the
vehicle's mass, the
funnel walls the lighter ``wall_damping_ns_per_m``, since a lateral push at a probe tip moves a much
smaller effective mass through the yaw inertia):

- **funnel wall**: the probe's front disk (radius ``probe_radius_m``, at the tip, perpendicular to P x)
  against the cone; penetration is measured along the wall normal and the force pushes the probe back
  along it (towards the axis and out of the funnel). Past the seat the wall is the throat's cylinder.
- **seat**: the probe tip against the bottom of the funnel, ``x = mouth_x_m + depth_m``.
- **face**: a probe tip outside every funnel mouth, or a hull point, against the plane ``x = mouth_x_m``
  within the face's extent (``contact.face_y_m``, ``contact.face_z_m``). A point more than
  ``panel_thickness_m`` past the face (past the seat, for a probe in a funnel) is behind the panel and
  feels nothing: the panel's back and sides are not modelled.
- **friction** on the seat and on probe tips against the face: viscous
  (``friction_damping_ns_per_m``), capped at Coulomb's ``friction_coefficient`` times the normal force. The
  cone walls are frictionless, so they guide the probes in.

A probe is **seated** while its tip is within ``seat_tolerance_m`` of its funnel's seat and radially inside
the throat (up to ``radial_tolerance_m`` of penetration). The vehicle is docked while all probes are seated.
There is no latch (as in the paper): it stays docked only while it pushes.

The contact points are placed with the vehicle's full attitude (roll, pitch and yaw relative to the level
panel), and their velocities include the vehicle's roll and pitch rates.

Simplifications: each probe's front disk is treated as perpendicular to P x whatever the vehicle's attitude
(the small yaw and pitch errors of a docking make the tilt of a 2 cm probe negligible); only the probe's
front disk and the listed hull
points can touch the panel, not the rest of the frame; friction only as described; the panel is rigid.
Contact forces are computed from the state at the start of each (sub)step, so ``tank.yaml`` keeps the
stiffness within what the integrator's step resolves and the world sub-steps near the panel. The springs are
soft (about 1 mm under the 35 N push) and the damper cannot pull, so a push released as a step in force
lets the seats throw the vehicle back at a few mm/s; released through the thrusters' lag it does not.

>>> from iauv.vehicles.layout import load_layout, load_panel, T_world_panel
>>> from iauv.vehicles.stub.dynamics import RigidBodyState
>>> model = ContactModel(load_panel(), load_layout())
>>> tau, seated = model.wrench(T_world_panel(load_panel()), RigidBodyState.at([-3.0, 0.0, 3.0]))
>>> float(abs(tau).sum()), seated
(0.0, (False, False, False))
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array, rotation_rows
from iauv.vehicles.layout import LayoutConfig, PanelConfig
from iauv.vehicles.stub.config import ContactConfig, TankConfig, WallsConfig, load_tank_config
from iauv.vehicles.stub.dynamics import RigidBodyState


class ContactModel:
    """Penalty contact between the vehicle's probes and bow and the panel's funnels and face."""

    def __init__(self, panel_cfg: PanelConfig, layout_cfg: LayoutConfig,
                 contact_cfg: ContactConfig | None = None) -> None:
        cc = contact_cfg if contact_cfg is not None else load_tank_config().contact
        f = panel_cfg.funnels
        if len(layout_cfg.probes_tip_m) != len(f.centres_yz_m):
            raise ValueError(f"{len(layout_cfg.probes_tip_m)} probes for {len(f.centres_yz_m)} funnels")
        self.cfg = cc
        self.k = float(cc.stiffness_n_per_m)
        self.c = float(cc.damping_ns_per_m)
        self.c_wall = float(cc.wall_damping_ns_per_m)
        self.mu = float(cc.friction_coefficient)
        self.c_t = float(cc.friction_damping_ns_per_m)
        self.mouth_x = float(f.mouth_x_m)
        self.depth = float(f.depth_m)
        self.seat_x = self.mouth_x + self.depth
        self.r_mouth = float(f.mouth_radius_m)
        self.r_throat = float(f.throat_radius_m)
        self.r_probe = float(layout_cfg.probe_radius_m)
        self.slope = (self.r_mouth - self.r_throat) / self.depth   # -dR/dx of the cone wall
        self.wall_norm = math.sqrt(1.0 + self.slope * self.slope)
        self.centres = [(float(y), float(z)) for y, z in f.centres_yz_m]
        self.probes = [tuple(float(v) for v in p) for p in layout_cfg.probes_tip_m]
        self.hull = [tuple(float(v) for v in p) for p in cc.hull_points_m]
        self.face_y = (float(cc.face_y_m[0]), float(cc.face_y_m[1]))
        self.face_z = (float(cc.face_z_m[0]), float(cc.face_z_m[1]))
        self.seat_tol = float(cc.seat_tolerance_m)
        self.radial_tol = float(cc.radial_tolerance_m)
        self.reach_m = max(math.hypot(p[0], p[1]) for p in self.probes + self.hull)
        # Reach along any direction (a pitched or rolled vehicle brings z offsets forward).
        self.reach_3d_m = max(math.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2) for p in self.probes + self.hull)
        # Beyond this depth past the face a point is behind the panel: nothing there touches it.
        self.thickness = float(cc.panel_thickness_m)
        self.back_x = self.seat_x + self.thickness
        self.hull_reach_m = max((math.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2) for p in self.hull),
                                default=-math.inf)
        self._unseated = (False,) * len(self.probes)

    # -----------------------------------------------------------------------------------------------------

    def may_touch(self, panel: tuple[float, float, float, float], eta: list[float], margin_m: float) -> bool:
        """Whether any contact point may be within ``margin_m`` of touching the panel (the world sub-steps
        then). ``panel = (x, y, z, yaw)`` of P in the world."""
        px0, py0, _, ppsi = panel
        qx = math.cos(ppsi) * (eta[0] - px0) + math.sin(ppsi) * (eta[1] - py0)
        return qx + self.reach_m > self.mouth_x - margin_m and qx - self.reach_m < self.back_x

    def wrench(self, T_world_panel: ArrayLike, state: RigidBodyState) -> tuple[Array, tuple[bool, ...]]:
        """Body wrench ``[X, Y, Z, K, M, N]`` of the contact forces on the vehicle (about its centre of
        mass) and the per-probe seated flags."""
        T = np.asarray(T_world_panel, dtype=float)
        tau, seated = self.wrench_lists(
            (T[0, 3], T[1, 3], T[2, 3], math.atan2(T[1, 0], T[0, 0])),
            state.eta.tolist(), state.nu.tolist())
        return np.array(tau), seated

    def wrench_lists(self, panel: tuple[float, float, float, float], eta: list[float],
                     nu: list[float]) -> tuple[list[float], tuple[bool, ...]]:
        """:meth:`wrench` on plain numbers: ``panel = (x, y, z, yaw)`` of P in the world (P level)."""
        px0, py0, pz0, ppsi = panel
        cp, sp = math.cos(ppsi), math.sin(ppsi)
        dxw = eta[0] - px0
        dyw = eta[1] - py0
        # Vehicle origin in P and relative heading.
        qx = cp * dxw + sp * dyw
        mouth_x = self.mouth_x
        if qx + self.reach_3d_m < mouth_x:   # nothing can reach the face: the common, cheap case
            return [0.0] * 6, self._unseated
        qy = -sp * dxw + cp * dyw
        qz = eta[2] - pz0
        # R_P_body = Rz(-panel yaw) R_world_body = R(roll, pitch, yaw - panel yaw), as rows of floats.
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_rows(eta[3], eta[4], eta[5] - ppsi)
        u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
        k, c, c_wall = self.k, self.c, self.c_wall
        mu, c_t = self.mu, self.c_t
        r_mouth, r_throat, r_probe = self.r_mouth, self.r_throat, self.r_probe
        depth, slope, wall_norm = self.depth, self.slope, self.wall_norm
        thickness = self.thickness
        fy_lo, fy_hi = self.face_y
        fz_lo, fz_hi = self.face_z
        centres = self.centres
        X = Y = Z = K = M = N = 0.0
        seated = []

        for i, (bx, by, bz) in enumerate(self.probes):
            a = qx + r00 * bx + r01 * by + r02 * bz - mouth_x      # how far the tip is past the face
            if a <= 0.0 or a > depth + thickness:
                seated.append(False)
                continue
            y = qy + r10 * bx + r11 * by + r12 * bz
            z = qz + r20 * bx + r21 * by + r22 * bz
            # Velocity of the tip, v + omega x b in the body frame, then in P.
            vbx = u + q * bz - r * by
            vby = v + r * bx - p * bz
            vbz = w + p * by - q * bx
            vx = r00 * vbx + r01 * vby + r02 * vbz
            vy = r10 * vbx + r11 * vby + r12 * vbz
            vz = r20 * vbx + r21 * vby + r22 * vbz
            # The funnel the tip is in: its own first (the mouths do not overlap), else the nearest.
            fy, fz = centres[i]
            ey_best = y - fy
            ez_best = z - fz
            rho2_best = ey_best * ey_best + ez_best * ez_best
            j_best = i
            if rho2_best >= r_mouth * r_mouth:
                for j, (fy, fz) in enumerate(centres):
                    ey = y - fy
                    ez = z - fz
                    rho2 = ey * ey + ez * ez
                    if rho2 < rho2_best:
                        j_best, rho2_best, ey_best, ez_best = j, rho2, ey, ez
            rho = math.sqrt(rho2_best)
            fx = fy_ = fz_ = 0.0
            normal = 0.0          # normal force of a seat or face contact, for friction
            if rho >= r_mouth:
                # Outside every mouth: the face stops the tip (unless it is already behind the panel).
                if fy_lo <= y <= fy_hi and fz_lo <= z <= fz_hi and a <= thickness:
                    f = k * a + c * vx
                    if f > 0.0:
                        fx = -f
                        normal = f
                seated.append(False)
            else:
                if rho > 1e-9:
                    ny, nz = ey_best / rho, ez_best / rho
                    v_rad = vy * ny + vz * nz
                else:
                    ny = nz = v_rad = 0.0
                if a < depth:
                    # Cone wall: g = rho + r_p - R(a), R(a) = R_mouth - slope a; normal (slope, 1)/norm.
                    g = rho + r_probe - r_mouth + slope * a
                    if g > 0.0:
                        f = (k * g + c_wall * (slope * vx + v_rad)) / wall_norm
                        if f > 0.0:
                            fx = -f * slope / wall_norm
                            fr = f / wall_norm
                            fy_ = -fr * ny
                            fz_ = -fr * nz
                else:
                    # Throat cylinder and seat.
                    g = rho + r_probe - r_throat
                    if g > 0.0:
                        f = k * g + c_wall * v_rad
                        if f > 0.0:
                            fy_ = -f * ny
                            fz_ = -f * nz
                    f = k * (a - depth) + c * vx
                    if f > 0.0:
                        fx = -f
                        normal = f
                seated.append(j_best == i and a >= depth - self.seat_tol
                              and rho + r_probe <= r_throat + self.radial_tol)
            if normal > 0.0:
                # Friction on the seat or face: viscous, capped by Coulomb's mu N.
                speed = math.sqrt(vy * vy + vz * vz)
                if speed > 1e-12:
                    ft = c_t * speed
                    cap = mu * normal
                    if ft > cap:
                        ft = cap
                    fy_ -= ft * vy / speed
                    fz_ -= ft * vz / speed
            if fx != 0.0 or fy_ != 0.0 or fz_ != 0.0:
                # To the body frame and the moment about the centre of mass.
                fbx = r00 * fx + r10 * fy_ + r20 * fz_
                fby = r01 * fx + r11 * fy_ + r21 * fz_
                fbz = r02 * fx + r12 * fy_ + r22 * fz_
                X += fbx
                Y += fby
                Z += fbz
                K += by * fbz - bz * fby
                M += bz * fbx - bx * fbz
                N += bx * fby - by * fbx

        if qx + self.hull_reach_m >= mouth_x:
            for bx, by, bz in self.hull:
                a = qx + r00 * bx + r01 * by + r02 * bz - mouth_x
                if a <= 0.0 or a > thickness:
                    continue
                y = qy + r10 * bx + r11 * by + r12 * bz
                z = qz + r20 * bx + r21 * by + r22 * bz
                if not (fy_lo <= y <= fy_hi and fz_lo <= z <= fz_hi):
                    continue
                vx = r00 * (u + q * bz - r * by) + r01 * (v + r * bx - p * bz) + r02 * (w + p * by - q * bx)
                f = k * a + c * vx
                if f <= 0.0:
                    continue
                # The face pushes along -P x: (-f, 0, 0) in P, R_P_body^T of it in the body frame.
                fbx = -r00 * f
                fby = -r01 * f
                fbz = -r02 * f
                X += fbx
                Y += fby
                Z += fbz
                K += by * fbz - bz * fby
                M += bz * fbx - bx * fbz
                N += bx * fby - by * fbx
        return [X, Y, Z, K, M, N], tuple(seated)


class TankWalls:
    """The tank's walls, floor and surface as penalty forces on a sphere of ``hull_radius_m`` around the
    centre of mass (the surface keeps the centre of mass in the water). Simplified: no moments."""

    def __init__(self, tank: TankConfig) -> None:
        w: WallsConfig = tank.walls
        ox, oy, oz = (float(v) for v in tank.origin_ned_m)
        sx, sy, sz = (float(v) for v in tank.size_m)
        r = float(w.hull_radius_m)
        self.lo = (ox + r, oy + r, oz)
        self.hi = (ox + sx - r, oy + sy - r, oz + sz - r)
        self.k = float(w.stiffness_n_per_m)
        self.c = float(w.damping_ns_per_m)

    def inside(self, position_ned_m: ArrayLike) -> bool:
        p = [float(v) for v in position_ned_m]
        return all(lo <= x <= hi for lo, x, hi in zip(self.lo, p, self.hi, strict=True))

    def force_ned(self, eta: list[float], velocity_ned: tuple[float, float, float]) -> tuple[float, ...]:
        out = [0.0, 0.0, 0.0]
        for i in range(3):
            x = eta[i]
            if x < self.lo[i]:
                f = self.k * (self.lo[i] - x) - self.c * velocity_ned[i]
                out[i] = f if f > 0.0 else 0.0
            elif x > self.hi[i]:
                f = self.k * (x - self.hi[i]) + self.c * velocity_ned[i]
                out[i] = -f if f > 0.0 else 0.0
        return tuple(out)

    def wrench_lists(self, eta: list[float], nu: list[float]) -> list[float] | None:
        """Body wrench of the walls, or None when the vehicle touches none (the common case)."""
        x, y, z = eta[0], eta[1], eta[2]
        lo, hi = self.lo, self.hi
        if lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]:
            return None
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_rows(eta[3], eta[4], eta[5])
        u, v, w = nu[0], nu[1], nu[2]
        vel = (r00 * u + r01 * v + r02 * w, r10 * u + r11 * v + r12 * w, r20 * u + r21 * v + r22 * w)
        fn, fe, fd = self.force_ned(eta, vel)
        return [r00 * fn + r10 * fe + r20 * fd, r01 * fn + r11 * fe + r21 * fd,
                r02 * fn + r12 * fe + r22 * fd, 0.0, 0.0, 0.0]
