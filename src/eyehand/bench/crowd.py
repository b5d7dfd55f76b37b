"""Benchmark: ``bar-crowd`` at several sizes, simulated seconds per wall second, and the cost per
agent-tick split into vision (render + scan), memory (observe + re-expression), behaviour (decide)
and motion (trajectories, gaze, forward kinematics). Built-in renderer, passive attention at 5 Hz,
60 Hz simulation, one process (renders of one tick on the world's threads, 2 on 2 cores).

The cost curve (default sizes 10, 100, 300, 1000, 3000 in one run), the ratio of the cost per
agent-tick at 1000 agents to that at 100 per stage (``flatness_1000_over_100``: flat within 2x is
the goal), the largest measured crowd that holds real time, and the resident memory per agent.

:func:`hearing_cost` (``python -m eyehand.bench.crowd hearing``): the crowd at 100 agents with a
sound every second against the same crowd without, alternating; the hearing stage's own cost per
agent-tick and both totals (docs/hearing.md#hearing-cost).

:func:`human_motor_cost` (``python -m eyehand.bench.crowd human-motor``): the crowd at 100 agents
with the human eye-hand coordination (gaze before hand, saccadic suppression, foveal inspection
only where the eyes point, motor noise) on against off, alternating (docs/benchmarks.md)."""

from __future__ import annotations

import gc
import os
import platform
import time

import numpy as np

from ..validate import TIME_EPS

SOUND_DB, SOUND_S = 70.0, 0.3  # the hearing variant's sounds: a glass set down hard somewhere in the room


def _one(
    n_agents: int,
    seconds: float,
    seed: int = 0,
    warmup: float = 0.25,
    sound_every_s: float | None = None,
    sound_db: float = SOUND_DB,
    threads: int | None = None,
    params: dict | None = None,
) -> dict:
    """One crowd run; with ``sound_every_s`` an impact sound (``sound_db`` at 1 m, no source: it
    enters no memory, but a loud one turns heads) at a seeded place among the agents, that often.
    ``threads`` is the world's render threads (None: the world's default); ``params``: behaviour
    parameters (:class:`eyehand.behaviour.BehaviourParams` fields) given to every agent."""
    from dataclasses import replace

    from ..scenarios import build_world, load

    data = load("bar-crowd", agents=n_agents, seed=seed)
    gc.collect()
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    w = build_world(data, record=False, score_events=False, threads=threads)  # the simulation, not its evaluation
    if params:
        for a in w.agents.values():
            a.params = a.state.motor.params = replace(a.params, **params)
    setup = time.perf_counter() - t0
    w.run(warmup)  # compile/caches, first looks
    for k in w.stage_seconds:
        w.stage_seconds[k] = 0.0
    looks0 = sum(a.vision_seconds for a in w.agents.values())  # the looks' own time, all threads
    renders0 = sum(a.n_renderings for a in w.agents.values())
    heard0 = sum(len(a.heard) for a in w.agents.values())
    tick_times = []
    n_ticks = round(seconds / w.dt)
    rng = np.random.default_rng(seed + 1)
    roots = np.array([a.root2world[:3, 3] for a in w.agents.values()])
    lo, hi = roots.min(axis=0) - 1.0, roots.max(axis=0) + 1.0
    next_sound, n_sounds = w.time, 0
    t0 = time.perf_counter()
    for _ in range(n_ticks):
        s = time.perf_counter()
        if sound_every_s is not None and w.time >= next_sound - TIME_EPS:
            p = rng.uniform(lo, hi)
            w.emit_sound(sound_db, SOUND_S, position=(float(p[0]), float(p[1]), 0.75), kind="impact")
            next_sound += sound_every_s
            n_sounds += 1
        w.step()
        tick_times.append(time.perf_counter() - s)
    wall = time.perf_counter() - t0
    agent_ticks = n_ticks * n_agents
    renders = sum(a.n_renderings for a in w.agents.values()) - renders0
    statuses = [a.requests[-1].status.value for a in w.agents.values() if a.requests and a.requests[-1].status]
    tt = np.array(tick_times) * 1e3
    rss1 = _rss_mb()
    threads = w.threads
    w.close()
    return {
        "agents": n_agents,
        "threads": threads,
        "simulated_s": n_ticks * w.dt,
        "wall_s": wall,
        "setup_s": setup,
        "realtime_factor": (n_ticks * w.dt) / wall,
        "tick_ms_median": float(np.median(tt)),
        "tick_ms_p99": float(np.percentile(tt, 99)),
        "renderings_per_s": renders / (n_ticks * w.dt),
        "us_per_agent_tick": {k: 1e6 * v / agent_ticks for k, v in w.stage_seconds.items()},
        "us_per_agent_tick_total": 1e6 * wall / agent_ticks,
        # the renders' own cost, added over the render threads (the "vision" stage is the wait)
        "render_us_per_agent_tick": 1e6 * (sum(a.vision_seconds for a in w.agents.values()) - looks0) / agent_ticks,
        "reached": statuses.count("reached"),
        "requests_done": len(statuses),
        "sounds": n_sounds,
        "heard": sum(len(a.heard) for a in w.agents.values()) - heard0,
        # freed memory of a smaller crowd run before may be reused, so the growth is a lower bound
        "rss_mb": rss1,
        "rss_kb_per_agent": 1024.0 * (rss1 - rss0) / n_agents,
    }


def _rss_mb() -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def long_run(n_agents: int = 100, minutes: float = 10.0, seed: int = 0, reach_every_s: float = 30.0) -> dict:
    """Memory over a long run: RSS after the first 30 simulated seconds and at the end (MB)."""
    from ..scenarios import build_world
    from ..scenarios.crowd import crowd_scenario

    seconds = 60.0 * minutes
    data = crowd_scenario(
        n_agents, seed=seed, duration=seconds, reaches_per_agent=max(1, int(seconds // reach_every_s))
    )
    w = build_world(data, record=False)
    samples = []
    t0 = time.perf_counter()
    step_s = 30.0
    while w.time < seconds - TIME_EPS:
        w.run(min(step_s, seconds - w.time))
        samples.append((round(w.time, 3), _rss_mb()))
    wall = time.perf_counter() - t0
    done = [r for a in w.agents.values() for r in a.requests if r.status is not None]
    return {
        "agents": n_agents,
        "simulated_s": w.time,
        "wall_s": wall,
        "realtime_factor": w.time / wall,
        "rss_mb_start": samples[0][1],
        "rss_mb_end": samples[-1][1],
        "rss_samples": samples,
        "requests_done": len(done),
        "reached": sum(r.status.value == "reached" for r in done),
    }


def hearing_cost(
    n_agents: int = 100,
    seconds: float = 3.0,
    sound_every_s: float = 1.0,
    repeats: int = 3,
    seed: int = 0,
    sound_db: float = SOUND_DB,
) -> dict:
    """The crowd with a sound every ``sound_every_s`` against the same crowd without, alternating
    (``repeats`` runs each, medians): the hearing stage's own cost per agent-tick (propagation to
    every agent, level, masking, localisation, orienting, memory) and the total per agent-tick.
    A loud sound (``SOUND_DB``, 70 dB) turns every head in the room and raises attention (more
    looks): the total then measures that behaviour too; a quiet one (40 dB: heard within 10 m,
    below the orienting levels) measures hearing alone."""
    runs: dict[str, list] = {"without": [], "with": []}
    for _ in range(repeats):
        runs["without"].append(_one(n_agents, seconds, seed))
        runs["with"].append(_one(n_agents, seconds, seed, sound_every_s=sound_every_s, sound_db=sound_db))

    total = {k: float(np.median([r["us_per_agent_tick_total"] for r in v])) for k, v in runs.items()}
    return {
        "benchmark": "crowd_hearing",
        "agents": n_agents,
        "simulated_s_per_run": seconds,
        "sound_every_s": sound_every_s,
        "sound_db": sound_db,
        "repeats": repeats,
        "sounds_per_run": runs["with"][0]["sounds"],
        "heard_per_run": runs["with"][0]["heard"],
        "hearing_us_per_agent_tick": float(np.median([r["us_per_agent_tick"]["hearing"] for r in runs["with"]])),
        "total_us_per_agent_tick": total,
        "total_ratio_with_over_without": total["with"] / total["without"],
        "stages_us_per_agent_tick": _median_stages(runs),
    }


# The human eye-hand coordination of docs/behaviour.md switched off: the hand starts with the gaze,
# percepts enter memory mid-saccade, the grasp point is inspected wherever the eyes point (the
# widest fovea allowed), and the motor command is noiseless.
HUMAN_MOTOR_OFF = {"hand_delay": 0.0, "saccadic_suppression": False, "fovea_deg": 90.0, "motor_noise": 0.0}


def human_motor_cost(n_agents: int = 100, seconds: float = 3.0, repeats: int = 3, seed: int = 0) -> dict:
    """The crowd with the human eye-hand coordination on (the defaults) against off
    (``HUMAN_MOTOR_OFF``), alternating, ``repeats`` runs each: medians of the total and per stage
    (µs per agent-tick), and the ratio on / off."""
    runs: dict[str, list] = {"off": [], "on": []}
    _one(n_agents, 0.5, seed)  # kernels loaded before the first timed run
    for _ in range(repeats):
        runs["off"].append(_one(n_agents, seconds, seed, params=HUMAN_MOTOR_OFF))
        runs["on"].append(_one(n_agents, seconds, seed))
    total = {k: float(np.median([r["us_per_agent_tick_total"] for r in v])) for k, v in runs.items()}
    tick = {k: float(np.median([r["tick_ms_median"] for r in v])) for k, v in runs.items()}
    return {
        "benchmark": "crowd_human_motor",
        "agents": n_agents,
        "simulated_s_per_run": seconds,
        "repeats": repeats,
        "off": HUMAN_MOTOR_OFF,
        "total_us_per_agent_tick": total,
        "tick_ms_median": tick,
        "total_ratio_on_over_off": total["on"] / total["off"],
        "tick_ratio_on_over_off": tick["on"] / tick["off"],
        "stages_us_per_agent_tick": _median_stages(runs),
        "reached": {k: [r["reached"] for r in v] for k, v in runs.items()},
    }


def print_human_motor(r: dict) -> None:
    print(
        f"bar-crowd, {r['agents']} agents, human eye-hand coordination on (defaults) and off ({r['off']}), "
        f"medians of {r['repeats']} alternating runs of {r['simulated_s_per_run']:g} s"
    )
    t, k = r["total_us_per_agent_tick"], r["tick_ms_median"]
    print(
        f"total: {t['on']:.1f} us/agent-tick on, {t['off']:.1f} off ({100 * (r['total_ratio_on_over_off'] - 1):+.1f}%); "
        f"median tick {k['on']:.2f} ms on, {k['off']:.2f} off ({100 * (r['tick_ratio_on_over_off'] - 1):+.1f}%)"
    )
    for name, v in r["stages_us_per_agent_tick"].items():
        print(f"  {name:>4}: " + ", ".join(f"{s} {x:.1f}" for s, x in v.items()))


def _median_stages(runs: dict[str, list]) -> dict:
    """Per variant, the median µs per agent-tick of each stage over its runs."""
    return {
        k: {s: float(np.median([r["us_per_agent_tick"][s] for r in v])) for s in v[0]["us_per_agent_tick"]}
        for k, v in runs.items()
    }


SIZES = (10, 100, 300, 1000, 3000)


def run(sizes=SIZES, seconds: float | None = None, seed: int = 0, threads: int | None = None) -> dict:
    """One row per crowd size (key: the size as a string), then the curve's summary.
    ``threads``: the world's render threads (None: its default)."""
    rows = {}
    for n in sizes:
        secs = seconds if seconds is not None else (3.0 if n <= 100 else 1.0)
        rows[str(n)] = _one(int(n), secs, seed, threads=threads)
    real_time = [r["agents"] for r in rows.values() if r["realtime_factor"] >= 1.0]
    out = {
        "benchmark": "crowd",
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
        },
        **rows,
        "largest_realtime_agents": max(real_time) if real_time else 0,
    }
    if "100" in rows and "1000" in rows:
        a, b = rows["100"], rows["1000"]
        flat = {k: b["us_per_agent_tick"][k] / max(a["us_per_agent_tick"][k], 1e-9) for k in a["us_per_agent_tick"]}
        flat["total"] = b["us_per_agent_tick_total"] / a["us_per_agent_tick_total"]
        out["flatness_1000_over_100"] = flat
    return out


def print_table(result: dict) -> None:
    print("bar-crowd, built-in renderer, passive attention 5 Hz, 60 Hz simulation, one process")
    print(
        f"{'agents':>7} {'threads':>7} {'rt factor':>10} {'tick med ms':>12} {'tick p99 ms':>12} {'renders/s':>10} "
        f"{'vision':>8} {'memory':>8} {'behav.':>8} {'motion':>8} {'scene':>8} {'total us/agent-tick':>20} "
        f"{'RSS MB':>8} {'kB/agent':>9}"
    )
    for r in result.values():
        if not isinstance(r, dict) or "agents" not in r:
            continue
        c = r["us_per_agent_tick"]
        print(
            f"{r['agents']:>7} {r['threads']:>7} {r['realtime_factor']:>10.2f} {r['tick_ms_median']:>12.2f} {r['tick_ms_p99']:>12.2f} "
            f"{r['renderings_per_s']:>10.0f} {c['vision']:>8.1f} {c['memory']:>8.1f} {c['behaviour']:>8.1f} "
            f"{c['motion']:>8.1f} {c['scene']:>8.1f} {r['us_per_agent_tick_total']:>20.1f} "
            f"{r['rss_mb']:>8.0f} {r['rss_kb_per_agent']:>9.0f}"
        )
    if "flatness_1000_over_100" in result:
        f = result["flatness_1000_over_100"]
        print("cost per agent-tick, 1000 agents / 100 agents: " + ", ".join(f"{k} {v:.2f}x" for k, v in f.items()))
    print(f"largest measured crowd in real time: {result.get('largest_realtime_agents', 0)} agents")


def print_hearing(result: dict) -> None:
    r = result
    print(
        f"bar-crowd, {r['agents']} agents, a {r['sound_db']:g} dB sound every {r['sound_every_s']:g} s "
        f"({r['sounds_per_run']} sounds, {r['heard_per_run']} hearings a run), medians of {r['repeats']} "
        f"alternating runs of {r['simulated_s_per_run']:g} s"
    )
    t = r["total_us_per_agent_tick"]
    print(f"hearing stage: {r['hearing_us_per_agent_tick']:.2f} us/agent-tick")
    print(
        f"total: {t['with']:.1f} us/agent-tick with sounds, {t['without']:.1f} without "
        f"({100 * (r['total_ratio_with_over_without'] - 1):+.1f}%)"
    )
    for k, v in r["stages_us_per_agent_tick"].items():
        print(f"  {k:>8}: " + ", ".join(f"{s} {x:.1f}" for s, x in v.items()))


if __name__ == "__main__":  # python -m eyehand.bench.crowd [hearing]
    import sys

    if sys.argv[1:2] == ["human-motor"]:
        print_human_motor(human_motor_cost())
    elif sys.argv[1:2] == ["hearing"]:  # then optionally the levels, dB at 1 m (default 70 and 40)
        for level in [float(v) for v in sys.argv[2:]] or [SOUND_DB, 40.0]:
            print_hearing(hearing_cost(sound_db=level))
    else:
        print_table(run())
