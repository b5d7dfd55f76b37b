"""Memory benchmark: update cost per observation and per head motion, 10 / 100 / 1000 objects.

For each model (``iconic``, ``layered``) and each size ``n`` the memory first holds ``n`` objects
(setup, timed apart). Then, in the steady state:

- ``observe_all``: one look that sees all ``n`` objects (positions jittered by 1 mm), reported per
  observation (look time / n);
- ``observe_one``: one look that sees one object while the other ``n - 1`` are classified through a
  batched view query (in view or not, covered or not), per look;
- ``head_motion``: ``on_view_moved`` for a 1-degree head yaw, per motion (all ``n`` re-expressed);
- ``observe_table`` and ``observe_table_quality``: one look that sees all ``n`` objects as the scan
  delivers them (a vision ``Percept`` with an ``ObservationTable``), per observation: without the
  estimate-quality terms (no box cut, exact estimates), and with them (every other box cut, the
  estimates' standard deviations 1-5 cm along the view axes: the moved test's quality terms and
  the refinement of cut views). ``quality_ratio`` is with / without (medians).

Each figure is the median and p99 of ``repeats`` timed calls, microseconds
(``time.perf_counter_ns``). The peer is the obvious unbatched memory: a dict of ``Observation``
objects re-expressed one by one (spherical -> point -> transform -> spherical) on a head motion;
``ratios`` gives peer / iconic for the head motion.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

SIZES = (10, 100, 1000)


def _stats_us(ns: Sequence[float]) -> dict:
    a = np.asarray(ns, dtype=np.float64) / 1000.0
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99))}


class _BatchedView:
    """A cheap batched view query (a 120 x 90 degree frustum, nothing covered)."""

    def places_in_view(self, P):
        az = np.arctan2(P[:, 0], P[:, 1])
        el = np.arctan2(P[:, 2], np.hypot(P[:, 0], P[:, 1]))
        return (P[:, 1] > 0) & (np.abs(az) < np.radians(60)) & (np.abs(el) < np.radians(45))

    def places_covered(self, P):
        return np.zeros(len(P), dtype=bool)

    def place_in_view(self, p):
        return bool(self.places_in_view(np.asarray(p)[None])[0])

    def place_covered(self, p):
        return False


def _points(rng, n):
    from eyehand.transforms import cartesian_from_spherical

    return cartesian_from_spherical(
        np.column_stack([rng.uniform(0.3, 5.0, n), rng.uniform(-2.5, 2.5, n), rng.uniform(-1.0, 1.0, n)])
    )


def _naive_head_motion(obs: dict, old2new: np.ndarray) -> dict:
    """The unbatched peer: re-express each Observation on its own."""
    from eyehand.transforms import cartesian_from_spherical, spherical_from_cartesian
    from eyehand.vision.observation import Observation

    R, t = old2new[:3, :3], old2new[:3, 3]
    out = {}
    for oid, o in obs.items():
        p = cartesian_from_spherical((o.distance, o.azimuth, o.elevation))
        r, chi, psi = spherical_from_cartesian(R @ p + t)
        out[oid] = Observation(oid, float(chi), float(psi), float(r), o.time, o.pixel_count)
    return out


def _table_percept(ids, P, time_s: float, quality: bool, rng):
    """A vision Percept whose ObservationTable holds the points P (n, 3): with ``quality`` every
    other box cut (both sides of the x axis) and standard deviations 1-5 cm; else none."""
    from eyehand.transforms import spherical_from_cartesian
    from eyehand.vision.camera import Camera
    from eyehand.vision.percept import Percept
    from eyehand.vision.scan import ObservationTable

    n = len(ids)
    sph = spherical_from_cartesian(P)
    pix = np.full(n, 40, dtype=np.int64)
    extra = {}
    if quality:
        cut = np.where(np.arange(n) % 2 == 0, 3, 0).astype(np.int64)
        sig = rng.uniform(0.01, 0.05, (n, 3)) * np.where(cut[:, None] != 0, 1.0, 0.2)
        extra = {"cut": cut, "outline_seen": np.where(cut != 0, 0.6, 1.0), "sigma": sig}
    else:
        extra = {"cut": np.zeros(n, dtype=np.int64), "outline_seen": np.ones(n), "sigma": np.zeros((n, 3))}
    tab = ObservationTable(np.asarray(ids, dtype=np.int64), sph, pix, time_s, **extra)
    cam = Camera(width=8, height=6)
    return Percept(
        time_s,
        np.eye(4),
        tab,
        np.zeros((cam.height, cam.width), dtype=np.int32),
        np.full((cam.height, cam.width), np.inf, dtype=np.float32),
        cam,
    )


def _bench_table(make, n: int, repeats: int, seed: int, quality: bool) -> dict:
    """Per-observation cost of table looks that see all n objects (see the module doc)."""
    rng = np.random.default_rng(seed)
    P = _points(rng, n)
    ids = np.arange(1, n + 1)
    mem = make()
    mem.observe(_table_percept(ids, P, 0.0, quality, rng), 0.0)
    looks = [
        _table_percept(ids, P + rng.normal(0.0, 0.001, P.shape), 0.01 * (k + 1), quality, rng) for k in range(repeats)
    ]
    ns = []
    for k, look in enumerate(looks):
        a = time.perf_counter_ns()
        mem.observe(look, 0.01 * (k + 1))
        ns.append((time.perf_counter_ns() - a) / n)
    return _stats_us(ns)


def _bench_model(make, n: int, repeats: int, seed: int) -> dict:
    from eyehand.memory import observations_from_points
    from eyehand.transforms import rot_z, transform

    rng = np.random.default_rng(seed)
    P = _points(rng, n)
    ids = np.arange(1, n + 1)
    t0 = time.perf_counter()
    mem = make()
    mem.observe(observations_from_points(ids, P, 0.0, 40), 0.0, eye2world=np.eye(4))
    setup_s = time.perf_counter() - t0
    view = _BatchedView()
    # percepts are made before timing: they come from vision
    looks = [
        observations_from_points(ids, P + rng.normal(0.0, 0.001, P.shape), 0.01 * (k + 1), 40) for k in range(repeats)
    ]
    ns_all: list[float] = []
    tk = 0.0
    for k, look in enumerate(looks):
        tk = 0.01 * (k + 1)
        a = time.perf_counter_ns()
        mem.observe(look, tk)
        ns_all.append((time.perf_counter_ns() - a) / n)
    one = [observations_from_points([1 + (k % n)], P[k % n][None], tk + 0.01 * (k + 1), 40) for k in range(repeats)]
    ns_one = []
    for k, look in enumerate(one):
        a = time.perf_counter_ns()
        mem.observe(look, tk + 0.01 * (k + 1), view=view)
        ns_one.append(time.perf_counter_ns() - a)
    step = transform(rot_z(np.radians(-1.0)))
    pose = mem.view_pose
    ns_head = []
    for _ in range(repeats):
        new = pose @ step
        a = time.perf_counter_ns()
        mem.on_view_moved(pose, new)
        ns_head.append(time.perf_counter_ns() - a)
        pose = new
    plain = _bench_table(make, n, repeats, seed, quality=False)
    qual = _bench_table(make, n, repeats, seed, quality=True)
    return {
        "setup_s": setup_s,
        "observe_table": plain,
        "observe_table_quality": qual,
        "quality_ratio": qual["median_us"] / plain["median_us"],
        "observe_all_per_observation": _stats_us(ns_all),
        "observe_one": _stats_us(ns_one),
        "head_motion": _stats_us(ns_head),
        "remembered": len(mem),
    }


def _bench_peer(n: int, repeats: int, seed: int) -> dict:
    from eyehand.memory import observations_from_points
    from eyehand.transforms import invert, rot_z, transform

    rng = np.random.default_rng(seed)
    obs = observations_from_points(np.arange(1, n + 1), _points(rng, n), 0.0, 40)
    old2new = invert(transform(rot_z(np.radians(-1.0))))
    ns = []
    for _ in range(repeats):
        a = time.perf_counter_ns()
        obs = _naive_head_motion(obs, old2new)
        ns.append(time.perf_counter_ns() - a)
    return {"head_motion": _stats_us(ns)}


def run(json: bool = False, sizes=SIZES, repeats: int = 300, seed: int = 0) -> dict:
    """Run the benchmark; returns a JSON-serialisable dict (``json`` is accepted for the CLI,
    which decides how to print it).

    Keys: ``models`` {model: {str(n): {setup_s, observe_all_per_observation, observe_one,
    head_motion, observe_table, observe_table_quality, quality_ratio, remembered}}} with
    ``{median_us, p99_us}`` leaves; ``peer`` {str(n):
    {head_motion}}; ``ratios`` {str(n): peer / iconic head-motion median}; ``repeats``.
    """
    from eyehand.memory import IconicMemory, LayeredMemory
    from eyehand.memory.layered import Retention

    makers = {
        "iconic": IconicMemory,
        # limits off so that n objects stay remembered and the sizes compare
        "layered": lambda: LayeredMemory(iconic=Retention(None, None)),
    }
    res: dict = {"repeats": int(repeats), "sizes": [int(n) for n in sizes], "models": {}, "peer": {}, "ratios": {}}
    for name, make in makers.items():
        res["models"][name] = {str(n): _bench_model(make, int(n), int(repeats), seed) for n in sizes}
    for n in sizes:
        res["peer"][str(n)] = _bench_peer(int(n), max(20, int(repeats) // 5), seed)
        res["ratios"][str(n)] = (
            res["peer"][str(n)]["head_motion"]["median_us"]
            / res["models"]["iconic"][str(n)]["head_motion"]["median_us"]
        )
    return res


def table(res: dict) -> str:
    """The result as a plain-text table."""
    lines = [
        f"memory update cost, microseconds (median / p99 of {res['repeats']} calls)",
        "",
        f"{'model':<8} {'objects':>7} | {'observe, per obs':>17} | {'look seeing 1':>17} | {'head motion':>17}",
    ]
    lines.append("-" * len(lines[-1]))
    for name, by_n in res["models"].items():
        for n, r in by_n.items():
            cells = [
                f"{r[k]['median_us']:8.2f} / {r[k]['p99_us']:6.1f}"
                for k in ("observe_all_per_observation", "observe_one", "head_motion")
            ]
            lines.append(f"{name:<8} {n:>7} | " + " | ".join(cells))
    for n, r in res["peer"].items():
        lines.append(
            f"{'peer':<8} {n:>7} | {'':>17} | {'':>17} | "
            f"{r['head_motion']['median_us']:8.2f} / {r['head_motion']['p99_us']:6.1f}"
        )
    lines.append("")
    lines.append(
        "peer = dict of Observation re-expressed one by one; head-motion ratio peer / iconic: "
        + ", ".join(f"{n}: {v:.1f}x" for n, v in res["ratios"].items())
    )
    lines.append("")
    head = f"{'model':<8} {'objects':>7} | {'table look, per obs':>19} | {'+ quality terms':>17} | {'ratio':>5}"
    lines += [head, "-" * len(head)]
    for name, by_n in res["models"].items():
        for n, r in by_n.items():
            a, b = r["observe_table"], r["observe_table_quality"]
            lines.append(
                f"{name:<8} {n:>7} | {a['median_us']:10.3f} / {a['p99_us']:6.2f} | "
                f"{b['median_us']:8.3f} / {b['p99_us']:6.2f} | {r['quality_ratio']:5.2f}"
            )
    return "\n".join(lines)


def print_table(res: dict) -> None:
    """Print :func:`table` (the ``eyehand bench memory`` command calls this)."""
    print(table(res))
