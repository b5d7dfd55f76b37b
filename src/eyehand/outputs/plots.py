"""PNG plots of a run (matplotlib, Agg backend): per agent joint angles, hand speed profile,
hand-to-grasp distance with the phases shaded; belief error per object over time."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_path

PHASE_COLORS = {
    "look": "#dddddd", "memory_reach": "#f4c27a", "visual_reach": "#9cd3a8", "correction": "#5fb37a",
    "look_around": "#c9a0dc", "retract": "#f19c99", "search": "#9fc5e8", "done": "#ffffff", "idle": "#ffffff",
}
ARM_JOINTS = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion",
              "forearm_pronation", "wrist_flexion", "wrist_deviation")


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return path


def _shade(ax, t, phases):
    start = 0
    for i in range(1, len(phases) + 1):
        if i == len(phases) or phases[i] != phases[start]:
            ph = phases[start]
            if ph not in ("idle", "done"):
                ax.axvspan(t[start], t[min(i, len(t) - 1)], color=PHASE_COLORS.get(ph, "#eeeeee"), alpha=0.6, lw=0,
                           label=ph)
            start = i
    h, l = ax.get_legend_handles_labels()
    seen = {}
    for hh, ll in zip(h, l):
        seen.setdefault(ll, hh)
    if seen:
        ax.legend(seen.values(), seen.keys(), fontsize=7, loc="upper right")


def write_plots(world, folder) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tel = world.telemetry
    out = []
    for name, a in world.agents.items():
        rows = [r for r in tel.rows if r[1] == name]
        if len(rows) < 3:
            continue
        t = np.array([r[0] for r in rows])
        phases = [r[2] for r in rows]
        Q = np.degrees(np.asarray(tel.q[name]))
        side = "_r"
        reqs = [r for r in a.requests if r.hand]
        if reqs and reqs[-1].hand == "left":
            side = "_l"
        fig, ax = plt.subplots(figsize=(8, 4))
        for j in ARM_JOINTS:
            ax.plot(t, Q[:, a.model.index(j + side)], label=j + side, lw=1.2)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("joint angle (deg)")
        ax.set_title(f"{name}: arm joint angles")
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        out.append(_save(fig, folder / f"{name}_joints.png"))
        plt.close(fig)

        col = 5 if side == "_r" else 8
        P = np.array([r[col:col + 3] for r in rows], dtype=float)
        speed = np.linalg.norm(np.gradient(P, t, axis=0), axis=1)
        fig, ax = plt.subplots(figsize=(8, 3.5))
        _shade(ax, t, phases)
        ax.plot(t, speed, color="k", lw=1.3)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("hand speed (m/s)")
        ax.set_title(f"{name}: hand speed profile (palm point)")
        fig.tight_layout()
        out.append(_save(fig, folder / f"{name}_hand_speed.png"))
        plt.close(fig)

        d = np.array([r[14] for r in rows], dtype=float)
        fig, ax = plt.subplots(figsize=(8, 3.5))
        _shade(ax, t, phases)
        ax.plot(t, d * 100.0, color="k", lw=1.3)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("hand to grasp point (cm)")
        ax.set_title(f"{name}: hand-to-target distance, phases shaded")
        fig.tight_layout()
        out.append(_save(fig, folder / f"{name}_hand_to_target.png"))
        plt.close(fig)

    if tel.beliefs:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        keys = sorted({(b[1], b[2]) for b in tel.beliefs})
        for agent, obj in keys:
            pts = [(b[0], b[9]) for b in tel.beliefs if b[1] == agent and b[2] == obj]
            tt, ee = zip(*pts)
            ax.plot(tt, np.array(ee) * 100.0, ".-", ms=2, lw=1, label=f"{agent}: {obj}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("belief error (cm)")
        ax.set_title("belief vs truth per remembered object")
        ax.legend(fontsize=7)
        fig.tight_layout()
        out.append(_save(fig, folder / "belief_error.png"))
        plt.close(fig)
    return out
