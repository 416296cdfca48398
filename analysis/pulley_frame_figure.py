"""The pulley-frame convention figure, docs/figures/pulley_frame.png (docs/any_robot.md).

Every point, angle and arc is computed by cdpr_pin.kinematics.cables.geometry (Eqs. 2.3-2.23),
so the figure shows what the code does. Panels (b) and (c) are the two cases of
:data:`CASES` (the same anchor, z_i as documented and flipped); tests/test_pulley_check.py
checks that the load-time check passes (b) and warns about (c).

Run: ``python analysis/pulley_frame_figure.py``
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdpr_pin.kinematics import cables

OUT = Path(__file__).resolve().parent.parent / "docs" / "figures" / "pulley_frame.png"
R_DRAW = 0.25  # pulley radius of the drawing [m] (exaggerated)
VARRHO = np.array([0.95, 0.55, 0.75])  # anchor A - D in world [m]
#: Pulley frames (columns x_i, y_i, z_i in world) of panels (b) and (c).
CASES = {"documented": np.eye(3), "flipped": np.diag([1.0, -1.0, -1.0])}


def cable(axes, varrho=VARRHO, r=R_DRAW) -> dict:
    """Geometry of one cable with D at the origin, the anchor at ``varrho`` (world)."""
    g = cables.geometry(varrho[None, None], np.zeros((1, 3)), axes[None], np.array([r]))
    out = {k: getattr(g, k)[0, 0] for k in ("swivel", "tangency", "lengths", "u", "n", "t")}
    out["B"] = g.exit_points(np.zeros((1, 3)), np.array([r]))[0, 0]
    out["C"] = r * out["u"]
    out["wrap_deg"] = float(np.degrees(np.pi - out["tangency"]))
    return out


def panel_3d(ax) -> None:
    g = cable(CASES["documented"])
    u, k = g["u"], np.array([0.0, 0.0, 1.0])
    phis = np.linspace(0, 2 * np.pi, 200)
    ax.plot(
        *(g["C"][:, None] + R_DRAW * (np.outer(u, np.cos(phis)) + np.outer(k, np.sin(phis)))),
        color="0.6",
        lw=1,
    )
    wrap = np.linspace(g["tangency"], np.pi, 60)
    ax.plot(
        *(g["C"][:, None] + R_DRAW * (np.outer(u, np.cos(wrap)) + np.outer(k, np.sin(wrap)))),
        color="tab:red",
        lw=3,
    )
    ax.plot(*np.column_stack([g["B"], VARRHO]), color="tab:red", lw=2)
    ax.plot([0, 0], [0, 0], [-0.7, 0], color="tab:red", lw=2, ls="--")
    ax.quiver(0, 0, -0.45, 0, 0, 0.25, color="tab:red", arrow_length_ratio=0.4)
    for vec, text, color in zip(np.eye(3), ("$x_i$", "$y_i$", "$z_i$ (swivel)"), "rgb"):
        ax.quiver(0, 0, 0, *(0.6 * vec), color=color, arrow_length_ratio=0.12, lw=2)
        ax.text(*(0.68 * vec), text, color=color, fontsize=10)
    ax.plot(*np.column_stack([np.zeros(3), 1.1 * u]), color="0.3", lw=1, ls=":")
    ax.text(*(1.12 * u), "u", fontsize=10)
    s = np.linspace(0, g["swivel"], 30)
    ax.plot(0.4 * np.cos(s), 0.4 * np.sin(s), 0 * s, color="k")
    ax.text(0.45 * np.cos(s[15]), 0.45 * np.sin(s[15]), 0.0, r"$\sigma_i$", fontsize=11)
    for point, text, color in (
        (VARRHO, "A", "k"),
        (np.zeros(3), "D", "k"),
        (g["B"], "B", "tab:red"),
    ):
        ax.scatter(*point, color=color, s=12)
        ax.text(*(point + np.array([0.03, 0.0, 0.04])), text, fontsize=11, color=color)
    ax.text(
        0.05,
        0.05,
        -0.62,
        "cable from the winch,\ntravelling along $+z_i$",
        fontsize=8,
        color="tab:red",
    )
    ax.set_title(
        "(a) pulley frame: $\\sigma_i$ = atan2($y_i \\cdot \\varrho$, $x_i \\cdot \\varrho$)"
        f" = {np.degrees(g['swivel']):.1f}°",
        fontsize=10,
    )
    ax.set_xlim(-0.2, 1.0), ax.set_ylim(-0.2, 1.0), ax.set_zlim(-0.7, 0.9)
    ax.set_box_aspect((1.2, 1.2, 1.6))
    ax.view_init(elev=18, azim=-60)
    ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])


def panel_plane(ax, case: str, title: str) -> None:
    """The pulley plane (u to the right, z_i up) of one case; same anchor A in both."""
    g = cable(CASES[case])
    z = CASES[case][:, 2]
    to_plane = lambda p: np.array([p @ g["u"], p @ z])  # noqa: E731
    C, B, A = (to_plane(p) for p in (g["C"], g["B"], VARRHO))
    phis = np.linspace(0, 2 * np.pi, 200)
    ax.plot(C[0] + R_DRAW * np.cos(phis), C[1] + R_DRAW * np.sin(phis), color="0.6", lw=1)
    wrap = np.linspace(g["tangency"], np.pi, 80)
    ax.plot(
        C[0] + R_DRAW * np.cos(wrap),
        C[1] + R_DRAW * np.sin(wrap),
        color="tab:red",
        lw=3,
        label=f"wrap π - ψ = {g['wrap_deg']:.1f}°",
    )
    ax.plot([B[0], A[0]], [B[1], A[1]], color="tab:red", lw=2)
    ax.annotate(
        "", xy=(0, 0), xytext=(0, -0.55), arrowprops={"arrowstyle": "->", "color": "tab:red"}
    )
    ax.axvline(0, color="b", lw=1, ls="--")
    ax.annotate(
        "", xy=(0, 0.5), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "b", "lw": 2}
    )
    ax.text(0.02, 0.47, "$+z_i$", color="b")
    psi = np.linspace(0, g["tangency"], 40)
    ax.plot(C[0] + 0.6 * R_DRAW * np.cos(psi), C[1] + 0.6 * R_DRAW * np.sin(psi), color="k", lw=1)
    ax.text(
        C[0] + 0.75 * R_DRAW * np.cos(g["tangency"] / 2),
        C[1] + 0.75 * R_DRAW * np.sin(g["tangency"] / 2),
        "ψ",
        fontsize=12,
    )
    ax.plot([C[0], B[0]], [C[1], B[1]], color="k", lw=0.8)
    for point, text in ((np.zeros(2), "D"), (C, "C"), (B, "B"), (A, "A")):
        ax.plot(*point, "ko", ms=4)
        ax.text(point[0] + 0.02, point[1] + 0.02, text, fontsize=11)
    ax.set_aspect("equal")
    ax.set_xlim(-0.3, 1.25), ax.set_ylim(-0.9, 0.95)
    ax.set_xlabel("u (from D to the pulley centre C) [m]")
    ax.set_ylabel("$z_i$ [m]")
    ax.set_title(
        f"{title}\nψ = {np.degrees(g['tangency']):.1f}°, l = {g['lengths']:.3f} m", fontsize=10
    )
    ax.legend(loc="lower right", fontsize=8)


def panel_plan(ax) -> None:
    """Plan view of the swivel axes of three embedded robots (arrow: z_i)."""
    from cdpr_pin.model.loader import load_robot
    from cdpr_pin.resources import robots_dir

    styles = {
        "thesis": ("tab:blue", "o"),
        "offset": ("tab:orange", "s"),
        "grab3": ("tab:green", "^"),
    }
    for name, (color, marker) in styles.items():
        robot = load_robot(None, robots_dir() / name / "pulleys.yaml")
        d, z = robot.pulleys.p_WD, robot.pulleys.R_WD[:, :, 2]
        _, p_WA = robot.anchors_batch(robot.home_pose[None])
        ax.plot(*p_WA[0].mean(axis=0)[:2], marker="x", color=color, ms=8)
        for k in range(len(d)):
            ax.plot(
                *d[k, :2],
                marker=marker,
                color=color,
                ms=6,
                ls="none",
                label=name if k == 0 else None,
            )
            if np.hypot(*z[k, :2]) > 0.1:
                ax.annotate(
                    "",
                    xy=d[k, :2] + 0.45 * z[k, :2],
                    xytext=d[k, :2],
                    arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5},
                )
            else:
                ax.text(d[k, 0] + 0.05, d[k, 1] + 0.05, "⊗" if z[k, 2] < 0 else "⊙", color=color)
            ax.text(d[k, 0] + 0.05, d[k, 1] - 0.15, str(k + 1), color=color, fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlim(-2.1, 2.1), ax.set_ylim(-1.6, 2.8)
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]")
    ax.set_title(
        "(d) swivel axes $z_i$ in plan (arrows; ⊗ down), x: centroid of the home anchors\n"
        "thesis cables 2, 4 (r = 0) and GRAB cables 1, 3 (by design) point away",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="lower center", ncol=3)
    ax.grid(alpha=0.3)


def main() -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 11))
    panel_3d(fig.add_subplot(2, 2, 1, projection="3d"))
    panel_plane(fig.add_subplot(2, 2, 2), "documented", "(b) the convention: A on the +z_i side")
    panel_plane(fig.add_subplot(2, 2, 3), "flipped", "(c) the same A, z_i and y_i flipped: warned")
    panel_plan(fig.add_subplot(2, 2, 4))
    fig.suptitle(
        "cdpr_pin pulley frame (Eqs. 2.3-2.23; r drawn 0.25 m): the cable arrives at D along "
        "+z_i and wraps the +z_i half of the groove to B.\nFlipping z_i mirrors ψ: "
        "ψ' = 2 acos(r/|CA|) - ψ, l' - l = r(ψ - ψ'); offset cable 1: ψ 125.5° -> 52.4°, "
        "l 1708.3 -> 1746.6 mm",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    OUT.parent.mkdir(exist_ok=True)
    fig.savefig(OUT, dpi=100)
    plt.close(fig)
    return OUT


if __name__ == "__main__":
    print(main())
