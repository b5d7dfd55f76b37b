"""``bar-crowd``: many tables, one seated agent and one glass per table, reaches at random times."""

from __future__ import annotations

import math

import numpy as np

from ..validate import check_int

DESCRIPTION = (
    "Many tables, one seated agent and one glass per table; each agent reaches for its own glass "
    "at a random time (--agents N, default 20)."
)


def crowd_scenario(
    n_agents: int, seed: int = 0, duration: float = 10.0, spacing: float = 2.5, reaches_per_agent: int = 1
) -> dict:
    n_agents = check_int("bar-crowd n_agents", n_agents, minimum=1)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7919]))
    cols = math.ceil(math.sqrt(n_agents))
    objects: list[dict[str, object]] = []
    agents: list[dict[str, object]] = []
    events: list[dict[str, object]] = []
    for i in range(int(n_agents)):
        x0, y0 = (i % cols) * spacing, (i // cols) * spacing
        heading = 0.0
        objects.append(
            {"name": f"table{i}", "shape": "box", "extents": [1.0, 0.7, 0.04], "position": [x0, y0 + 0.62, 0.70]}
        )
        objects.append(
            {"name": f"chair{i}", "shape": "box", "extents": [0.44, 0.42, 0.04], "position": [x0, y0 + 0.06, 0.40]}
        )
        objects.append(
            {
                "name": f"chair_back{i}",
                "shape": "box",
                "extents": [0.44, 0.03, 0.45],
                "position": [x0, y0 - 0.165, 0.645],
            }
        )
        gx = x0 + 0.20 + float(rng.uniform(-0.08, 0.08))
        gy = y0 + 0.55 + float(rng.uniform(-0.05, 0.05))
        objects.append(
            {"name": f"glass{i}", "shape": "cylinder", "radius": 0.035, "height": 0.12, "position": [gx, gy, 0.78]}
        )
        agents.append(
            {
                "name": f"agent{i}",
                "posture": "seated",
                "position": [x0, y0],
                "heading_deg": heading,
                "gaze_deg": [0.0, -30.0],
                "attention": "passive",
            }
        )
        for k in range(reaches_per_agent):
            span = max(duration - 3.0, 0.6) / reaches_per_agent
            t = 0.5 + k * span + float(rng.uniform(0.0, max(span - 0.5, 0.1)))
            events.append({"at": round(t, 4), "do": "reach", "agent": f"agent{i}", "target": f"glass{i}"})
    return {
        "name": "bar-crowd",
        "description": DESCRIPTION,
        "world": {"dt": 1.0 / 60.0, "duration": duration, "seed": int(seed)},
        "objects": objects,
        "agents": agents,
        "events": events,
    }
