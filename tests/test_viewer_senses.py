"""Sounds, hearing, touches and partial beliefs: in telemetry, in the recording (senses.csv,
beliefs.csv) and drawn by the live and the replay viewers (viser scene nodes, 127.0.0.1 only)."""

from __future__ import annotations

import csv
import json
import math
import socket

import numpy as np
import pytest

CLINK_AT = (0.48, 0.0, 0.78)  # bar-clink's scripted glass and clink, world m
CLINK_T = 1.0
CHAIR_BACK = (np.array([0.0, -0.165, 0.645]), np.array([0.44, 0.03, 0.45]))  # bar-drink's box: centre, extents


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rows(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def point(r, prefix="") -> np.ndarray:
    return np.array([float(r[f"{prefix}{c}"]) for c in "xyz"])


@pytest.fixture
def server():
    from eyehand.viewer.net import start_server

    srv = start_server("127.0.0.1", free_port())
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def clink(tmp_path_factory):
    from eyehand.run import run_scenario

    out = tmp_path_factory.mktemp("clink") / "run"
    run_scenario("bar-clink", out=str(out), duration=3.0, echo=None)
    return out


@pytest.fixture(scope="module")
def drink(tmp_path_factory):
    from eyehand.run import run_scenario

    out = tmp_path_factory.mktemp("drink") / "run"
    run_scenario("bar-drink", out=str(out), duration=3.2, echo=None)
    return out


def nodes(server) -> dict:
    return server.scene._handle_from_node_name


# ---------------------------------------------------------------------- the recording
def test_clink_recording_has_the_sound_at_its_place_heard_within_the_localisation_error(clink):
    from eyehand.hearing import HearingParams
    from eyehand.hearing.localise import azimuth_sd
    from eyehand.viewer.recording import load_recording

    sense = rows(clink / "senses.csv")
    sounds = [r for r in sense if r["event"] == "sound"]
    assert len(sounds) == 1
    s = sounds[0]
    assert (s["object"], s["kind"], s["agent"]) == ("glass", "impact", "")
    assert float(s["time"]) == pytest.approx(CLINK_T) and float(s["duration_s"]) == pytest.approx(0.8)
    assert float(s["level_db"]) == pytest.approx(70.0)
    assert np.allclose(point(s), CLINK_AT, atol=1e-6)  # the scripted place
    heard = [r for r in sense if r["event"] == "heard"]
    assert [float(r["time"]) for r in heard] == pytest.approx([1.0, 1.5])  # onset, then every 0.5 s while it rings
    assert int(s["heard_by"]) == 1 and all(r["agent"] == "alice" and r["sound"] == s["sound"] for r in heard)
    # cross-check against summary.json's heard list (another path out of the agent)
    summary = json.loads((clink / "summary.json").read_text())["agents"]["alice"]["heard"]
    assert [h["time"] for h in summary] == pytest.approx([float(r["time"]) for r in heard])
    for h, r in zip(summary, heard):
        assert np.allclose(h["heard_at"], point(r, "heard_"), atol=1e-3)
        assert h["level_db"] == pytest.approx(float(r["level_db"]), abs=0.01)
    # the perceived direction against the truth, in the head frame from scene.glb's head poses
    rec = load_recording(clink)
    alice = rec.agents["alice"]
    head = next(tr for tr in alice.segments if tr.name == "alice.head")
    params = HearingParams()
    for r in heard:
        k = rec.index_at(float(r["time"]))  # the posture the hearing used: the tick's start
        ears = point(r, "ears_")
        assert np.allclose(ears, alice.eye2world[k][:3, 3], atol=2e-4)  # the eyes' midpoint in scene.glb
        R = head.poses[k][:3, :3]
        p_true = R.T @ (np.asarray(CLINK_AT) - ears)
        az_true = math.atan2(p_true[0], p_true[1])
        el_true = math.atan2(p_true[2], math.hypot(p_true[0], p_true[1]))
        az, el, d = float(r["azimuth"]), float(r["elevation"]), float(r["distance_m"])
        if r["confused"] == "True":
            az = math.pi - az  # a front-back confusion mirrors the direction
        err = math.atan2(math.sin(az - az_true), math.cos(az - az_true))
        assert abs(err) < 4 * azimuth_sd(az_true, params), (r["time"], math.degrees(err))
        assert abs(el - el_true) < 4 * math.radians(params.el_sd_deg)
        # the heard place is the heard direction and distance from the ears, in the head's axes
        c = math.cos(el)
        h_head = d * np.array([c * math.sin(float(r["azimuth"])), c * math.cos(float(r["azimuth"])), math.sin(el)])
        assert np.allclose(point(r, "heard_"), ears + R @ h_head, atol=2e-3)
        assert float(r["level_db"]) == pytest.approx(70.0 - 20 * math.log10(np.linalg.norm(p_true)), abs=0.05)


def test_drink_recording_has_the_touch_on_the_chair_back(drink):
    sense = rows(drink / "senses.csv")
    touches = [r for r in sense if r["event"] == "contact"]
    summary = json.loads((drink / "summary.json").read_text())["agents"]["alice"]["contacts"]
    assert len(touches) == len(summary) >= 1
    for r, c in zip(touches, summary):
        assert (r["agent"], r["object"], r["segment"]) == ("alice", c["object"], c["segment"])
        assert float(r["time"]) == pytest.approx(c["time"]) and float(r["depth_m"]) == pytest.approx(
            c["depth_m"], abs=1e-5
        )
        assert r["expected"] == str(c["expected"])
    r = touches[0]
    assert (r["object"], r["segment"], r["expected"]) == ("chair_back", "upper_arm_r", "False")
    # the point lies on the box's surface: inside the extents, on one face
    centre, ext = CHAIR_BACK
    p = point(r) - centre
    assert np.all(np.abs(p) <= ext / 2 + 1e-4)
    assert np.min(ext / 2 - np.abs(p)) < 1e-3
    # and on the upper arm: within the capsule radius of its axis in scene.glb, at that tick
    from eyehand.body import build_humanoid
    from eyehand.viewer.recording import load_recording

    rec = load_recording(drink)
    model = build_humanoid(1.75)
    cap = next(c for c in model.capsules if c.segment == "upper_arm_r")
    arm = next(tr for tr in rec.agents["alice"].segments if tr.name == "alice.upper_arm_r")
    T = arm.poses[rec.index_at(float(r["time"]) + 1 / 60)]  # the stopped posture, at the end of the tick
    a, b = T[:3, :3] @ np.asarray(cap.p0) + T[:3, 3], T[:3, :3] @ np.asarray(cap.p1) + T[:3, 3]
    u = np.clip(np.dot(point(r) - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    assert abs(np.linalg.norm(point(r) - (a + u * (b - a))) - cap.radius) < 3e-3


def test_partial_beliefs_are_in_telemetry_with_the_memory_state(drink):
    from eyehand.scenarios import build_world, load

    beliefs = rows(drink / "beliefs.csv")
    states = {r["state"] for r in beliefs}
    assert "partial" in states and "seen" in states
    assert {r["layer"] for r in beliefs} <= {"iconic", "stm", "ltm", "heard", "touch"}
    events = rows(drink / "events.csv")
    partial_events = {(r["agent"], r["object"]) for r in events if r["event"] == "partial"}
    assert {(r["agent"], r["object"]) for r in beliefs if r["state"] == "partial"} <= partial_events
    # each row is the memory's own state at that tick (a world run by hand, compared as it goes)
    w = build_world(load("bar-drink"), record=True)
    tel = w.telemetry
    checked = 0
    for step in range(1, 61):
        w.step()
        if (step - 1) % tel.beliefs_every:
            continue
        for t, agent, name, *_rest, state, layer in [b for b in tel.beliefs if b[0] == pytest.approx(w.time)]:
            b = w.agents[agent].memory.believed(w.object_named(name).object_id)
            assert (state, layer) == (b.visibility.value, b.source)
            checked += 1
    assert checked > 20 and any(b[-2] == "partial" for b in tel.beliefs)


def test_a_new_sense_event_kind_is_one_line(monkeypatch):
    """Registering a touch observation kind with the ContactEvent fields fills its rows."""
    from dataclasses import dataclass

    from eyehand.world import telemetry

    @dataclass(frozen=True)
    class Touch:
        time: float
        segment: str
        object_id: int
        depth_m: float
        expected: bool
        p_in_world: tuple
        kind: str = "touch"

    monkeypatch.setitem(telemetry.SENSE_EVENTS, "touch", telemetry.touch_fields)  # the one line

    class FakeWorld:
        class sounds:
            sounds: list = []

    log = telemetry.SenseLog(FakeWorld())
    log.on_event("alice", Touch(1.5, "hand_r", 7, 0.0, True, (0.1, 0.2, 0.3)), "glass")
    row = dict(zip(telemetry.SENSE_COLUMNS, log.rows[0]))
    assert (row["event"], row["object"], row["segment"], row["expected"]) == ("touch", "glass", "hand_r", True)
    assert (row["x"], row["y"], row["z"]) == (0.1, 0.2, 0.3) and row["sound"] is None


# ---------------------------------------------------------------------- the viewers
def test_replay_draws_the_ring_the_heard_line_and_partial_ghosts(clink, server):
    from eyehand.viewer.recording import load_recording
    from eyehand.viewer.replay import ReplayViewer
    from eyehand.viewer.senses import PARTIAL_COLOR, RING_END_M, RING_START_M, ring_state

    rec = load_recording(clink)
    v = ReplayViewer(rec, server)
    heard = [r for r in rows(clink / "senses.csv") if r["event"] == "heard"]
    for t in (1.2, 1.6):
        v.commands.put("seek", t)
        v.frame(0.0)
        tk = float(rec.times[rec.index_at(t)])
        ring = nodes(server)["/senses/sound/s0"]
        assert ring.visible and np.allclose(ring.position, CLINK_AT)
        radius, opacity = ring_state(rec.sounds[0], tk)
        assert RING_START_M < radius < RING_END_M and ring.scale == pytest.approx(radius)
        assert ring.opacity == pytest.approx(opacity)
        n = 0 if t < 1.5 else 1  # the latest localisation shown
        line = nodes(server)[f"/senses/heard/h{n}"]
        assert line.visible
        assert np.allclose(line.points[0], [point(heard[n], "ears_"), point(heard[n], "heard_")], atol=1e-5)
        ball = nodes(server)[f"/senses/heard/h{n}/place"]
        assert np.allclose(ball.position, point(heard[n], "heard_"), atol=1e-5)
        assert "sound: impact glass 70 dB" in v.status_md.content
    v.commands.put("seek", 2.6)  # the clink (0.8 s) is over, and the heard lines (1 s) too
    v.frame(0.0)
    assert not any(n.startswith(("/senses/sound/", "/senses/heard/")) for n in nodes(server))
    v.commands.put("seek", 1.2)  # seeking back shows them again
    v.frame(0.0)
    assert nodes(server)["/senses/sound/s0"].visible and nodes(server)["/senses/heard/h0"].visible
    # ghosts: the belief's state picks the look, at a sample with a partial belief
    a = rec.agents["alice"]
    i = next(j for j, (_, st) in enumerate(a.belief_states) if "partial" in st.values())
    v.commands.put("seek", a.belief_states[i][0] + 0.01)
    v.frame(0.0)
    assert a.beliefs[i][0] == a.belief_states[i][0] and set(v._ghosts) >= set(a.beliefs[i][1])
    for name, state in a.belief_states[i][1].items():
        h, partial = v._ghosts[name], state == "partial"
        assert h.visible and h.wireframe == partial and (tuple(h.color) == PARTIAL_COLOR) == partial
        assert np.allclose(h.position, a.beliefs[i][1][name])
    assert "amber wireframe" in v.legend_md.content


def test_replay_draws_the_touch_marker(drink, server):
    from eyehand.viewer.recording import load_recording
    from eyehand.viewer.replay import ReplayViewer
    from eyehand.viewer.senses import TOUCH_SHOW_S, TOUCH_UNEXPECTED

    rec = load_recording(drink)
    marked = [r for r in rows(drink / "senses.csv") if r["segment"] and r["x"]]  # touch marks, in order
    k, touch = next((k, r) for k, r in enumerate(marked) if r["event"] == "contact")
    v = ReplayViewer(rec, server)
    t = float(touch["time"])
    for seek, on in ((t - 0.5, False), (t + 0.1, True), (min(t + TOUCH_SHOW_S + 0.1, rec.times[-1]), None)):
        v.commands.put("seek", seek)
        v.frame(0.0)
        h = nodes(server).get(f"/senses/touch/t{k}")
        if on is False:
            assert h is None or not h.visible
        elif on:
            assert h.visible and np.allclose(h.position, point(touch), atol=1e-6)
            assert tuple(h.color) == TOUCH_UNEXPECTED
            assert "touch: alice upper\\_arm\\_r on chair\\_back (unexpected)" in v.status_md.content


def test_live_viewer_draws_the_clink_and_the_heard_place(server):
    from eyehand.scenarios import build_world, load
    from eyehand.viewer.live import LiveViewer
    from eyehand.viewer.senses import SOUND_COLORS

    w = build_world(load("bar-clink"), record=False)
    v = LiveViewer(w, server, title="bar-clink")
    while w.time < CLINK_T + 0.05:
        v.frame(1 / 30)
    a = w.agents["alice"]
    ring = nodes(server)["/senses/sound/s0"]
    assert ring.visible and np.allclose(ring.position, CLINK_AT) and tuple(ring.color) == SOUND_COLORS["impact"]
    obs, p_heard = a.heard[0]
    line = nodes(server)["/senses/heard/h0"]
    assert line.visible and np.allclose(line.points[0][1], p_heard, atol=1e-5)
    assert np.linalg.norm(line.points[0][0] - a.eye2world[:3, 3]) < 0.05  # from the ears (the head barely moved)
    assert v._sense_log.rows == []  # drained every frame: a long session keeps nothing
    while w.time < CLINK_T + 2.0:
        v.frame(1 / 30)
    assert "/senses/sound/s0" not in nodes(server)  # pruned once over
    # partial beliefs of the selected agent are amber wireframes, the others not
    from eyehand.viewer.senses import PARTIAL_COLOR

    seen = 0
    for oid, (h, *_r) in v._ghosts.items():
        b = a.memory.believed(oid)
        if b is None or not h.visible:
            continue
        partial = b.visibility.value == "partial"
        assert h.wireframe == partial and (tuple(h.color) == PARTIAL_COLOR) == partial
        seen += partial
    assert seen >= 1


def test_live_viewer_marks_the_touch_where_the_run_recorded_it(drink, server):
    from eyehand.scenarios import build_world, load
    from eyehand.viewer.live import LiveViewer
    from eyehand.viewer.senses import TOUCH_UNEXPECTED

    marked = [r for r in rows(drink / "senses.csv") if r["segment"] and r["x"]]  # touch marks, in order
    k, touch = next((k, r) for k, r in enumerate(marked) if r["event"] == "contact")
    w = build_world(load("bar-drink"), record=False)
    v = LiveViewer(w, server, title="bar-drink")
    w.emit_sound(10.0, 0.1, source="glass")  # below the threshold (nobody turns): a row drained before the touch
    while w.time < float(touch["time"]) + 0.05:
        v.frame(1 / 15)  # 4 ticks a frame; drained every frame, so the touch comes after many drains
    h = nodes(server)[f"/senses/touch/t{k}"]
    assert h.visible and tuple(h.color) == TOUCH_UNEXPECTED
    assert np.allclose(h.position, point(touch), atol=1e-6)  # the same seed: the run's own point
    assert w.agents["alice"].contacts[0].time == pytest.approx(float(touch["time"]))


def test_bad_senses_rows_are_refused_naming_the_file(clink, tmp_path):
    import shutil

    from eyehand.viewer.net import ViewerError
    from eyehand.viewer.recording import load_recording

    d = tmp_path / "run"
    shutil.copytree(clink, d)
    text = (d / "senses.csv").read_text()
    (d / "senses.csv").write_text(text.replace(",0,0.48,", ",nan,0.48,", 1))
    with pytest.raises(ViewerError, match="senses.csv"):
        load_recording(d)
    (d / "senses.csv").write_text(text.replace("alice", "a" * 300, 1))
    with pytest.raises(ViewerError, match="senses.csv line"):
        load_recording(d)
    (d / "senses.csv").unlink()  # an older run: no marks, still a replay
    rec = load_recording(d)
    assert rec.sounds == [] and rec.heard == [] and rec.touches == []
