"""An independent check of a solution JSON: recomputes statics from the file alone (no solver code)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

LIMBS = ("rleg", "lleg", "rarm", "larm")


def statics_failures(d: dict[str, Any], tol_force: float = 1e-3, tol_len: float = 1e-5) -> list[str]:
    """Every violated physical fact, as text; empty when the posture is a valid static equilibrium.

    tol_force is relative to body weight (forces [N]) and to body weight × 1 m (torques [N·m]).
    """
    out: list[str] = []
    g = np.asarray(d["gravity"])
    mass = d["torso"]["mass"] + sum(s["mass"] for n in LIMBS for s in d["limbs"][n]["segments"])
    W = mass * float(np.linalg.norm(g))
    if abs(mass - d["total_mass"]) > 1e-9:
        out.append("total_mass differs from the sum of the masses")
    bodies = [(d["torso"]["mass"], np.asarray(d["torso"]["com"]))]
    for n in LIMBS:
        bodies += [(s["mass"], np.asarray(s["com"])) for s in d["limbs"][n]["segments"]]
    com = sum(m * c for m, c in bodies) / mass
    if np.linalg.norm(com - np.asarray(d["com"])) > tol_len:
        out.append("com differs from the mass-weighted segment CoMs")
    net_f = mass * g
    net_m = np.cross(com, mass * g)
    for n in LIMBS:
        L = d["limbs"][n]
        J = np.asarray(L["joints"])
        F, T = np.asarray(L["force"]), np.asarray(L["contact_torque"])
        net_f = net_f + F
        net_m = net_m + np.cross(J[2], F) + T
        ends = (J[1], np.asarray(L["ankle"]) if L.get("ankle") is not None else J[2])  # a sole's ankle
        for k, seg in enumerate(L["segments"]):
            if abs(np.linalg.norm(ends[k] - J[k]) - seg["length"]) > tol_len:
                out.append(f"{n}: segment {k} length is off")
        if L.get("ankle") is not None and L["mode"] == "contact" and L["contact_type"] == "patch":
            drop = ends[1] - J[2]  # a flat sole: the ankle above the sole point along the surface normal
            if np.linalg.norm(drop - np.asarray(L["surface_frame"])[2] * np.linalg.norm(drop)) > tol_len:
                out.append(f"{n}: ankle not above its sole along the surface normal")
        if L["mode"] in ("contact", "reach") and np.linalg.norm(J[2] - np.asarray(L["target"])) > tol_len:
            out.append(f"{n}: end point misses the target")
        if L["mode"] != "contact":
            if np.linalg.norm(F) > 1e-9 or np.linalg.norm(T) > 1e-9:
                out.append(f"{n}: force on a limb without contact")
        else:
            nx, ny, nz = np.asarray(L["surface_frame"])
            fn = F @ nz
            mu = L["friction"] / (math.sqrt(2.0) if d["friction_model"] == "inscribed" else 1.0)
            slack = tol_force * W
            if fn < -slack or abs(F @ nx) > mu * fn + slack or abs(F @ ny) > mu * fn + slack:
                out.append(f"{n}: force outside the friction pyramid")
            if L["contact_type"] == "patch":
                h = L["cop_half_width"]
                if h > L["patch_half_width"] / math.sqrt(2.0) + 1e-12:
                    out.append(f"{n}: CoP bound larger than the sole allows at any yaw")
                polygon = L.get("cop_polygon")
                if polygon is not None and fn > slack:  # the CoP, n × T / fn in (Nx, Ny), left of every edge
                    c = np.cross(nz, T) / fn
                    c2 = np.array([c @ nx, c @ ny])
                    P = np.asarray(polygon, dtype=float)
                    E = np.roll(P, -1, axis=0) - P
                    E /= np.linalg.norm(E, axis=1, keepdims=True)
                    if np.any(E[:, 0] * (c2[1] - P[:, 1]) - E[:, 1] * (c2[0] - P[:, 0]) < -slack / fn):
                        out.append(f"{n}: centre of pressure outside the sole's polygon")
                elif abs(T @ nx) > h * fn + slack or abs(T @ ny) > h * fn + slack:
                    out.append(f"{n}: centre of pressure outside the sole")
                # a flat square sole under uniform pressure resists at most ~0.77·μ·w·fn of twist
                if L["torsion_limit"] > 0.77 * mu * L["patch_half_width"]:
                    out.append(f"{n}: torsion bound larger than a sole of this size can give")
                if abs(T @ nz) > L["torsion_limit"] * fn + slack:
                    out.append(f"{n}: twisting moment beyond the torsion bound")
            elif np.linalg.norm(T) > 1e-9:
                out.append(f"{n}: contact torque at a point contact")
            if (ends[1] - J[1]) @ nz > tol_len:
                out.append(f"{n}: limb behind its contact surface")
        # joint torques: parent on child = -(moment of every distal external force about the joint)
        segs = L["segments"]
        distal = [
            [(segs[1]["mass"] * g, segs[1]["com"])],
            [(segs[0]["mass"] * g, segs[0]["com"]), (segs[1]["mass"] * g, segs[1]["com"])],
        ]
        for k, joint in ((1, J[1]), (0, J[0])):
            moment = np.cross(J[2] - joint, F) + T
            for f, c in distal[1 - k]:
                moment = moment + np.cross(np.asarray(c) - joint, f)
            tau = np.asarray(L["joint_torques"][k])
            if np.linalg.norm(tau + moment) > tol_force * W:
                out.append(f"{n}: joint torque {k} does not balance the distal loads")
    if np.linalg.norm(net_f) > tol_force * W:
        out.append(f"net force {np.round(net_f, 4).tolist()} N is not zero")
    if np.linalg.norm(net_m) > tol_force * W:
        out.append(f"net moment {np.round(net_m, 4).tolist()} N·m is not zero")
    return out
