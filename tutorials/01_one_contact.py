"""Tutorial 1 — one contact, step by step (Matuttis & Luding §2).

Run it with ``python tutorials/01_one_contact.py``; it prints each quantity of the model for two
12-gons that overlap, and writes ``tutorial-out/01_one_contact.png``.

What you will see, in the order of one step of the simulation:

1. the overlap polygon O = P_i ∩ P_j, its area A and its centroid S_ij (the force point);
2. the normal n, perpendicular to the line through the two points where the outlines cross;
3. the lever arms r_i, r_j and the characteristic length l = 2(|r_i| + |r_j|);
4. the elastic force Y·A/l, the damping force, the tangential spring, and the torques;
5. the same numbers from a `Simulation`, which runs these stages for every pair.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dempoly import ContactParams, Scene, Simulation, overlap, regular_polygon  # noqa: E402
from dempoly.contact import characteristic_length, damping_force, elastic_force, reduced_mass  # noqa: E402
from dempoly.geometry import world_vertices  # noqa: E402


def main(out: Path = Path("tutorial-out")) -> dict:
    out.mkdir(exist_ok=True)
    radius = 0.5e-3  # m: a 1 mm 12-gon, the paper's particle
    body = regular_polygon(12, radius)
    # Body i at the origin, body j to its upper right, pressed in by 20 µm and turned a little.
    ci, cj = np.array([0.0, 0.0]), np.array([0.96e-3, 0.05e-3])
    Pi = world_vertices(body, ci, 0.0)
    Pj = world_vertices(body, cj, 0.1)

    # 1. overlap polygon, area, force point
    ov = overlap(Pi, Pj)
    print(f"overlap area A = {ov.area:.4e} m², force point S_ij = {ov.centroid} m")
    # 2. the normal: perpendicular to the chord between the crossing points, from i into j
    print(f"crossing points X_a, X_b = {ov.points.tolist()}; normal n = {ov.normal}")
    # 3. lever arms and characteristic length
    r_i, r_j = ov.centroid - ci, ov.centroid - cj
    length = characteristic_length(np.hypot(*r_i), np.hypot(*r_j), reduced=False)
    print(
        f"|r_i| = {np.hypot(*r_i):.4e} m, |r_j| = {np.hypot(*r_j):.4e} m, l = 2(|r_i|+|r_j|) = {length:.4e} m"
    )
    # 4. forces: the elastic part Y A / l, and damping for j approaching at 1 cm/s
    params = ContactParams(Y=1e7, gamma_n=0.1, mu=0.3)
    mass = 5000.0 * 0.5 * 12 * radius**2 * np.sin(2 * np.pi / 12)  # ρ·A·thickness (1 m)
    f_e = elastic_force(ov.area, length, params.Y)
    u_n = -0.01  # m/s, negative: approaching
    f_v = damping_force(u_n, reduced_mass(mass, mass), params.Y, params.gamma_n)
    print(f"F_e = Y A / l = {f_e:.4e} N; F_v = -γ_n sqrt(Y m) u_n = {f_v:.4e} N")
    torque_j = r_j[0] * (f_e * ov.normal[1]) - r_j[1] * (f_e * ov.normal[0])
    print(f"torque on j from F_e alone (no friction!) = r_j × F = {torque_j:.4e} N m")

    # 5. the same contact inside a simulation
    scene = Scene(gravity=(0.0, 0.0), params=params)
    scene.add_body(body, ci)
    scene.add_body(body, cj, angle=0.1)
    sim = Simulation(scene, dt=1e-6, engine="reference")
    c = sim.contacts()
    print(
        f"simulation: contact {c['i'][0]}–{c['j'][0]}, area {c['area'][0]:.4e} m², F_n = {c['fn'][0]:.4e} N"
    )

    fig, ax = plt.subplots(figsize=(6, 5), dpi=120)
    for poly, name in ((Pi, "i"), (Pj, "j")):
        closed = np.vstack([poly, poly[:1]]) * 1e3
        ax.plot(closed[:, 0], closed[:, 1], label=f"body {name}")
    o = np.vstack([ov.polygon, ov.polygon[:1]]) * 1e3
    ax.fill(o[:, 0], o[:, 1], color="tab:red", alpha=0.5, label="overlap O")
    s = ov.centroid * 1e3
    ax.plot(*s, "k*", label="force point S_ij")
    ax.plot(*(ov.points * 1e3).T, "ko", ms=4, label="crossing points")
    ax.annotate("", xy=s + 0.15 * ov.normal, xytext=s, arrowprops={"arrowstyle": "->"})
    ax.set_xlim(0.2, 0.7)
    ax.set_ylim(-0.3, 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("Two 12-gons: overlap, force point and normal")
    fig.savefig(out / "01_one_contact.png", bbox_inches="tight")
    plt.close(fig)
    print(f"figure: {(out / '01_one_contact.png').resolve()}")
    return {"area": ov.area, "fn_by_hand": f_e, "fn_simulation": float(c["fn"][0])}


if __name__ == "__main__":
    main()
