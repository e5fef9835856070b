"""uavswarm.problems.plots: figures a reader can understand without the code (matplotlib, PNG)."""

from __future__ import annotations

import numpy as np
import torch

__all__ = [
    "radiation_pattern",
    "trajectories",
    "world_trajectories",
    "ga_fitness",
    "mission_path",
    "reward_curve",
    "save",
]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str) -> str:
    """Write the figure as a PNG atomically (a reader never sees half a file) and close it."""
    from uavswarm._io import atomic_write

    try:
        atomic_write(path, lambda f: fig.savefig(f, dpi=110, format="png"), suffix=".png")
    finally:
        _plt().close(fig)
    return path


def radiation_pattern(path: str) -> str:
    """The UAV's null-steering pattern (null at 0 deg), the 2-element array, and the jammer's table."""
    from uavswarm.physics.antenna import NullSteeringPattern, TablePattern, TwoElementNullPattern

    plt = _plt()
    ang = torch.linspace(-180, 180, 721, dtype=torch.float64)
    fig = plt.figure(figsize=(9, 4.2))
    for k, (title, pats) in enumerate(
        [
            (
                "UAV antenna, null at 0 deg",
                [
                    ("paper's null-steering pattern", NullSteeringPattern()),
                    ("2-element endfire array", TwoElementNullPattern()),
                ],
            ),
            ("Jammer antenna, main lobe at 0 deg", [("released table (standard preset)", TablePattern())]),
        ]
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="polar")
        for label, p in pats:
            g = p.gain_db(ang.abs()).numpy()
            ax.plot(np.deg2rad(ang.numpy()), g, label=label)
        ax.set_rlim(-40, 12)
        ax.set_title(title, fontsize=10)
        ax.legend(loc="lower center", fontsize=7, bbox_to_anchor=(0.5, -0.25))
    fig.suptitle("Antenna gain (dBi) vs angle off the null / main lobe", fontsize=11)
    fig.tight_layout()
    return save(fig, path)


def _cells(ax, geometry, shift=0.0):
    from matplotlib.patches import Rectangle

    for cell, color, label in (
        (geometry.start_cell, "tab:blue", "start cell"),
        (geometry.target_cell, "tab:green", "target cell"),
    ):
        ax.add_patch(
            Rectangle(
                (cell.x_min + shift, cell.y_min),
                cell.x_max - cell.x_min,
                cell.y_max - cell.y_min,
                fill=False,
                ls="--",
                lw=0.8,
                color=color,
                label=label,
            )
        )


def trajectories(samples: dict, path: str, index: int = 0, title: str = "") -> str:
    """One scene planned by every algorithm: {name: (trajectory [T, N, 2], jammer [2], fitness)}."""
    from uavswarm.physics.geometry import GeometryConfig

    plt = _plt()
    geo = GeometryConfig()
    names = list(samples)
    cols = min(4, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 2.6 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        traj, jam, fit, coll = samples[name]
        _cells(ax, geo)
        for i in range(traj.shape[1]):
            ax.plot(traj[:, i, 0], traj[:, i, 1], "-o", ms=2.5, lw=1)
            ax.plot(traj[0, i, 0], traj[0, i, 1], "ks", ms=3)
        c = traj[0].mean(0)
        d = np.asarray(jam) - c
        d = d / (np.linalg.norm(d) + 1e-9) * 25
        ax.annotate(
            "", xy=(c[0] + d[0], c[1] + d[1]), xytext=(c[0], c[1]), arrowprops=dict(arrowstyle="->", color="red", lw=1)
        )
        ax.set_title(f"{name}: F = {fit:.2e}" + (" (collision)" if coll else ""), fontsize=8)
        ax.set_xlim(-5, 125)
        ax.set_ylim(-5, 65)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    fig.suptitle(title or "Planned trajectories (squares: starts; red arrow: toward the jammer)", fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def world_trajectories(samples: dict, geometry, path: str, title: str = "") -> str:
    """One scene of a world beyond the paper, planned by every algorithm:
    {name: (trajectory [T, N, 2], jammer paths [T, J, 2], fitness, collision)}.

    The first panel is the whole scene: the cells, the first algorithm's swarm and every
    jammer's path over the epoch (a marker per timeslot, a cross at t = 0; a reactive jammer's
    path follows each plan, so each algorithm's is drawn); the others zoom on each algorithm's
    trajectories, with arrows from the swarm's centroid toward every jammer at the last timeslot."""
    plt = _plt()
    names = list(samples)
    cols = min(4, len(names) + 1)
    rows = -(-(len(names) + 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.0 * rows), squeeze=False)
    ax = axes.flat[0]
    _cells(ax, geometry)
    first = samples[names[0]][0]
    for i in range(first.shape[1]):
        ax.plot(first[:, i, 0], first[:, i, 1], "-", lw=0.8, color="tab:blue")
    styles = ["-", "--", ":", "-."]
    for k, name in enumerate(names):
        jp = samples[name][1]
        for j in range(jp.shape[1]):
            ax.plot(
                jp[:, j, 0],
                jp[:, j, 1],
                styles[k % len(styles)],
                marker="o",
                ms=2.5,
                lw=1,
                color="red",
                label="jammer paths" if k == 0 and j == 0 else None,
            )
            ax.plot(jp[0, j, 0], jp[0, j, 1], "kx", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("scene: swarm (blue) and jammers (red; x at t = 0)", fontsize=8)
    ax.tick_params(labelsize=6)
    box = [
        min(geometry.start_cell.x_min, geometry.target_cell.x_min),
        max(geometry.start_cell.x_max, geometry.target_cell.x_max),
        min(geometry.start_cell.y_min, geometry.target_cell.y_min),
        max(geometry.start_cell.y_max, geometry.target_cell.y_max),
    ]
    pad = 0.08 * (box[1] - box[0])
    for ax, name in zip(list(axes.flat)[1:], names):
        traj, jp, fit, coll = samples[name]
        _cells(ax, geometry)
        for i in range(traj.shape[1]):
            ax.plot(traj[:, i, 0], traj[:, i, 1], "-o", ms=2.0, lw=0.9)
            ax.plot(traj[0, i, 0], traj[0, i, 1], "ks", ms=2.5)
        c = traj[-1].mean(0)
        for j in range(jp.shape[1]):
            d = jp[-1, j] - c
            d = d / (np.linalg.norm(d) + 1e-9) * 0.2 * (box[1] - box[0])
            ax.annotate(
                "",
                xy=(c[0] + d[0], c[1] + d[1]),
                xytext=(c[0], c[1]),
                arrowprops=dict(arrowstyle="->", color="red", lw=1),
            )
        ax.set_title(f"{name}: F = {fit:.2e}" + (" (collision)" if coll else ""), fontsize=8)
        ax.set_xlim(box[0] - pad, box[1] + pad)
        ax.set_ylim(box[2] - pad, box[3] + pad)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(names) + 1 :]:
        ax.axis("off")
    fig.suptitle(title or "Planned trajectories against several or moving jammers", fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def ga_fitness(history: dict, path: str, title: str = "GA fitness evolution") -> str:
    """history: {"best", "mean", "min", "std", "feasible"} of tensors [G + 1, S] from GAResult."""
    plt = _plt()
    best = np.log10(1 + np.asarray(history["best"], dtype=np.float64))
    mean = np.log10(1 + np.asarray(history["mean"], dtype=np.float64))
    g = np.arange(best.shape[0])
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.plot(g, best.mean(1), label="best so far (mean over scenarios)")
    ax.fill_between(
        g, np.percentile(best, 10, 1), np.percentile(best, 90, 1), alpha=0.2, label="best: 10-90 % of scenarios"
    )
    ax.plot(g, mean.mean(1), label="population mean")
    ax.set_xlabel("generation")
    ax.set_ylabel("log10(1 + F)")
    ax2 = ax.twinx()
    ax2.plot(g, np.asarray(history["feasible"]).mean(1) * 100, color="tab:red", alpha=0.5, label="feasible share (%)")
    ax2.set_ylabel("feasible individuals (%)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="lower right")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def mission_path(traj: np.ndarray, epochs: int, path: str, jammer=None, target=None, title: str = "") -> str:
    """A mission: traj [E, T, N, 2] (NaN past the end), epochs flown."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    t = traj[:epochs].reshape(-1, traj.shape[-2], 2)
    for i in range(t.shape[1]):
        ax.plot(t[:, i, 0], t[:, i, 1], "-", lw=1, label=f"UAV {i + 1}")
    for e in range(epochs):
        ax.plot(traj[e, 0, :, 0], traj[e, 0, :, 1], "k.", ms=4)
    if target is not None:
        ax.plot(*target, "g*", ms=12, label="target")
    if jammer is not None:
        ax.annotate("jammer", xy=(0.02, 0.95), xycoords="axes fraction", color="red", fontsize=8)
        c = t[0].mean(0)
        d = np.asarray(jammer) - c
        d = d / (np.linalg.norm(d) + 1e-9) * 40
        ax.annotate(
            "", xy=(c[0] + d[0], c[1] + d[1]), xytext=(c[0], c[1]), arrowprops=dict(arrowstyle="->", color="red")
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7)
    ax.set_title(title or f"Multi-epoch mission: {epochs} epochs (dots: epoch starts)", fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def reward_curve(history, path: str, steps_per_iteration: int = 1, phase_split: int | None = None) -> str:
    """Mean reward and violation rate per PPO iteration, as a PNG."""
    plt = _plt()
    h = np.asarray(history, dtype=np.float64).reshape(-1, 3)
    k = max(1, steps_per_iteration)
    n_it = len(h) // k
    per_it = h[: n_it * k].reshape(n_it, k, 3).mean(1) if n_it else h
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(per_it[:, 0], label="mean reward = log10(1 + F), 0 on a violation")
    ax.plot(per_it[:, 1], label="mean log10(1 + F), violations included", alpha=0.6)
    ax.set_xlabel("PPO iteration")
    ax.set_ylabel("log10(1 + F)")
    ax2 = ax.twinx()
    ax2.plot(per_it[:, 2] * 100, color="tab:red", alpha=0.5, label="rule violations (%)")
    ax2.set_ylabel("rule violations (%)")
    if phase_split:
        ax.axvline(phase_split, color="grey", ls="--", lw=1)
        ax.text(phase_split, ax.get_ylim()[0], " random starts and jammers", color="grey", va="bottom")
    lines = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    labels = ax.get_legend_handles_labels()[1] + ax2.get_legend_handles_labels()[1]
    ax.legend(lines, labels, loc="lower right", fontsize=8)
    ax.set_title("PPO training (epoch mode)")
    fig.tight_layout()
    return save(fig, path)
