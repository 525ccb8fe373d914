#!/usr/bin/env python3
"""Draws the figures of `kiwi_design plot` (thesis Figs. 12, 13, 18-21, 28, 44a).

Usage: kiwi_design_plot.py PLOT_DATA.json OUT_DIR

Every number comes from the C++ tool (exact polytopes and ray casts); this script only draws
them. Matplotlib with the Agg backend: no display needed. Prints the files it wrote.
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402,F401
from matplotlib import cm  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

DPI = 100
SPACE_TITLES = {
    "accel_slip": "wheel slip",
    "accel_tip_over": "tip-over",
    "accel_torque": "motor torque (at rest)",
    "accel_all": "slip \u2229 tip-over \u2229 torque",
    "velocity_space": "velocity",
}


def closed(xs):
    return list(xs) + list(xs[:1])


def circle(radius, n=361):
    angles = [2 * math.pi * k / (n - 1) for k in range(n)]
    return [radius * math.cos(a) for a in angles], [radius * math.sin(a) for a in angles]


def robot_caption(data):
    robot = data["robot"]
    cog = robot["cog"]
    return ("%s: m = %g kg, I_z = %g kg m\u00b2, r = %g m, CoG (%g, %g, %g) m, \u03bc used = %.4g"
            % (os.path.basename(robot["config"]), robot["mass"], robot["inertia_z"], robot["base_radius"],
               cog[0], cog[1], cog[2], robot["usable_friction"]))


def section_axes(ax, title):
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.axhline(0, color="0.6", lw=0.6)
    ax.axvline(0, color="0.6", lw=0.6)
    ax.set_xlabel("$\\dot v_x$ [m/s\u00b2]")
    ax.set_ylabel("$\\dot v_y$ [m/s\u00b2]")
    ax.set_title(title)


def plot_section(data, name, out_dir, figure_ref):
    section = data["sections"][name]
    fig, ax = plt.subplots(figsize=(6.4, 6.0), dpi=DPI)
    if name == "accel_all":
        ax.fill(closed(section["x"]), closed(section["y"]), color="0.85", label="safe accelerations")
        for other, style in (("accel_slip", "--"), ("accel_tip_over", ":"), ("accel_torque", "-.")):
            s = data["sections"][other]
            ax.plot(closed(s["x"]), closed(s["y"]), style, lw=1.0, label=SPACE_TITLES[other])
    ax.plot(closed(section["x"]), closed(section["y"]), "k-", lw=2.0, label=SPACE_TITLES[name] + " limit")
    cx, cy = circle(section["min"])
    ax.plot(cx, cy, "b--", lw=1.2, label="direction-independent limit %.3f m/s\u00b2" % section["min"])
    for key, colour, text in (("min", "tab:blue", "min"), ("max", "tab:red", "max")):
        angle = math.radians(section[key + "_dir_deg"])
        ax.annotate("", xy=(section[key] * math.cos(angle), section[key] * math.sin(angle)), xytext=(0, 0),
                    arrowprops=dict(arrowstyle="->", color=colour, lw=1.5))
        ax.plot([], [], color=colour, label="%s %.3f m/s\u00b2 at %.1f\u00b0" % (text, section[key], section[key + "_dir_deg"]))
    section_axes(ax, "\u03be = 0 section: %s (cf. thesis %s)" % (SPACE_TITLES[name], figure_ref))
    if name == "accel_all":
        # The tip-over limit is far out (several m/s²); keep the safe set readable.
        reach = 1.6 * max(max(abs(v) for v in section["x"]), max(abs(v) for v in section["y"]))
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
    ax.legend(loc="lower left", fontsize=7, framealpha=0.9)
    fig.text(0.5, 0.01, robot_caption(data), ha="center", fontsize=6.5)
    path = os.path.join(out_dir, "section_%s.png" % name.replace("accel_", ""))
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_slip_sections_vs_h(data, out_dir):
    fig, ax = plt.subplots(figsize=(6.4, 6.0), dpi=DPI)
    colours = plt.cm.viridis([i / max(1, len(data["slip_sections_vs_h"]) - 1) for i in range(len(data["slip_sections_vs_h"]))])
    for colour, s in zip(colours, data["slip_sections_vs_h"]):
        if s["is_config"]:
            ax.plot(closed(s["x"]), closed(s["y"]), "k-", lw=2.2, label="h = %.2f r (config)" % s["h_over_r"])
        else:
            ax.plot(closed(s["x"]), closed(s["y"]), "-", color=colour, lw=1.2, label="h = %.1f r" % s["h_over_r"])
    section_axes(ax, "\u03be = 0 sections of the slip space vs CoG height (cf. thesis Fig. 18)")
    ax.legend(loc="lower left", fontsize=8)
    fig.text(0.5, 0.01, robot_caption(data), ha="center", fontsize=6.5)
    path = os.path.join(out_dir, "section_slip_vs_cog_height.png")
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_velocity_polar(data, out_dir):
    fig = plt.figure(figsize=(6.4, 6.4), dpi=DPI)
    ax = fig.add_subplot(111, projection="polar")
    series = data["velocity_polar"]
    positive = [s for s in series if s["fraction"] >= 0]
    colours = plt.cm.plasma([0.85 * i / max(1, len(positive) - 1) for i in range(len(positive))])
    for colour, s in zip(colours, positive):
        theta = [math.radians(t) for t in s["theta_deg"]]
        label = "\u03c9 = %.2f rad/s (%.0f %% of max)" % (s["omega"], 100 * s["fraction"])
        if max(s["speed"]) < 1e-9:
            ax.plot([0], [0], "o", color=colour, label=label + ": pure rotation")
        else:
            ax.plot(closed(theta), closed(s["speed"]), "-", color=colour, lw=2.5 if s["fraction"] == 0 else 1.3, label=label)
    for s in series:
        if s["fraction"] < 0:
            theta = [math.radians(t) for t in s["theta_deg"]]
            ax.plot(closed(theta), closed(s["speed"]), "--", color="0.4", lw=0.9)
    ax.plot([], [], "--", color="0.4", label="negative \u03c9 (25, 50, 75 %)")
    ax.set_title("Largest linear speed [m/s] by direction of (v_x, v_y) in base_link\nand angular velocity \u03c9 (cf. thesis Fig. 12)", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(-0.12, -0.06), fontsize=7, ncol=2)
    fig.subplots_adjust(bottom=0.25)
    path = os.path.join(out_dir, "velocity_polar.png")
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_psi(data, out_dir):
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.4), dpi=DPI, sharex=True)
    styles = ["k-o", "b-s"]
    for style, series in zip(styles, data["psi_vs_h"]):
        ax.plot(series["h_over_r"], series["psi"], style, ms=3, lw=1.2,
                label="\u03a8_f, %s (s = %.3f m)" % (series["label"], series["angular_scale"]))
        ax2.plot(series["h_over_r"], series["eps_max"], style[0] + "-", lw=1.2, label="\u03b5_max, " + series["label"])
        ax2.plot(series["h_over_r"], series["correlation"], style[0] + ":", lw=1.2, label="R, " + series["label"])
    ax.axhline(data["psi_cube"], color="r", ls="--", lw=1.0, label="cube (\u03c0/6)^(1/3) = %.4f" % data["psi_cube"])
    ax.axvline(data["robot"]["cog"][2] / data["robot"]["base_radius"], color="0.5", ls=":", lw=1.0, label="configured h")
    ax.set_ylabel("sphericity \u03a8_f [-]")
    ax.set_title("Unidirectionality of the slip space vs CoG height (cf. thesis Fig. 28)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax2.set_xlabel("CoG height h / r [-]  (h = 0 \u2026 4.5 r, step 0.1 r)")
    ax2.set_ylabel("vs h = 0: \u03b5_max, R [-]")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=7)
    fig.text(0.5, 0.005, robot_caption(data), ha="center", fontsize=6.5)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    path = os.path.join(out_dir, "psi_vs_cog_height.png")
    fig.savefig(path)
    plt.close(fig)
    return path


def draw_mesh(ax, mesh, title, labels):
    xs, ys, zs, d = mesh["x"], mesh["y"], mesh["z"], mesh["distance"]
    tri = mesh["triangles"]
    polys, shade = [], []
    for k in range(0, len(tri), 3):
        a, b, c = tri[k], tri[k + 1], tri[k + 2]
        polys.append([(xs[a], ys[a], zs[a]), (xs[b], ys[b], zs[b]), (xs[c], ys[c], zs[c])])
        shade.append((d[a] + d[b] + d[c]) / 3.0)
    norm = Normalize(vmin=min(d), vmax=max(d))
    collection = Poly3DCollection(polys, facecolors=cm.viridis(norm(shade)), edgecolors="none", alpha=1.0)
    ax.add_collection3d(collection)
    extent = max(max(abs(v) for v in xs), max(abs(v) for v in ys), max(abs(v) for v in zs))
    for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        setter(-extent, extent)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel(labels[0], fontsize=7)
    ax.set_ylabel(labels[1], fontsize=7)
    ax.set_zlabel(labels[2], fontsize=7)
    ax.tick_params(labelsize=6)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(matplotlib.ticker.MaxNLocator(5))
    ax.set_title(title, fontsize=9)
    ax.view_init(elev=25, azim=-60)
    mappable = cm.ScalarMappable(norm=norm, cmap=cm.viridis)
    mappable.set_array([])
    return mappable


def plot_velocity_3d(data, out_dir):
    fig = plt.figure(figsize=(6.4, 5.6), dpi=DPI)
    ax = fig.add_subplot(111, projection="3d")
    s = data["velocity_angular_scale"]
    mappable = draw_mesh(ax, data["meshes"]["velocity_space"], "Velocity space (cf. thesis Fig. 13)",
                         ("$v_x$ [m/s]", "$v_y$ [m/s]", "$s\\,\\omega$ [m/s]"))
    ax.set_title("Velocity space (cf. thesis Fig. 13); angular axis s\u00b7\u03c9, s = %.3f m" % s, fontsize=9)
    fig.colorbar(mappable, ax=ax, shrink=0.6, label="distance from origin = largest |(v_x, v_y, s\u03c9)| [m/s]")
    path = os.path.join(out_dir, "velocity_space_3d.png")
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_acceleration_3d(data, out_dir):
    fig = plt.figure(figsize=(9.6, 8.4), dpi=DPI)
    s = data["acceleration_angular_scale"]
    labels = ("$\\dot v_x$ [m/s\u00b2]", "$\\dot v_y$ [m/s\u00b2]", "$s\\,\\xi$ [m/s\u00b2]")
    for index, name in enumerate(("accel_slip", "accel_torque", "accel_tip_over", "accel_all")):
        ax = fig.add_subplot(2, 2, index + 1, projection="3d")
        title = SPACE_TITLES[name] + (" (cf. Fig. 19)" if name == "accel_slip" else "")
        if name == "accel_tip_over":
            title += " (prism along \u03be, cut)"
        mappable = draw_mesh(ax, data["meshes"][name], title, labels)
        fig.colorbar(mappable, ax=ax, shrink=0.55, pad=0.12, label="distance from origin [m/s\u00b2]")
    fig.suptitle("Acceleration spaces at rest, shaded by the distance from the origin\n"
                 "angular axis s\u00b7\u03be with s = %.3f m (the h = 0 slip space is then closest to a cube)" % s, fontsize=11)
    fig.text(0.5, 0.01, robot_caption(data), ha="center", fontsize=7)
    path = os.path.join(out_dir, "acceleration_spaces_3d.png")
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv):
    if len(argv) != 3:
        sys.stderr.write("usage: kiwi_design_plot.py PLOT_DATA.json OUT_DIR\n")
        return 2
    with open(argv[1]) as f:
        data = json.load(f)
    out_dir = argv[2]
    written = [
        plot_section(data, "accel_slip", out_dir, "Figs. 18, 21"),
        plot_section(data, "accel_tip_over", out_dir, "Fig. 20"),
        plot_section(data, "accel_torque", out_dir, "\u00a74.8"),
        plot_section(data, "accel_all", out_dir, "Figs. 21, 44a"),
        plot_slip_sections_vs_h(data, out_dir),
        plot_velocity_polar(data, out_dir),
        plot_psi(data, out_dir),
        plot_velocity_3d(data, out_dir),
        plot_acceleration_3d(data, out_dir),
    ]
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
