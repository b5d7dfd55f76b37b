"""World listeners hear the same memory events whether or not the memories skipped the body-segment
events while no listener heard them (EventLog.drops_segments, set by the world)."""

from __future__ import annotations

import json

from eyehand.scenarios import build_world, load


class Ear:
    """A world listener keeping every memory event it hears."""

    def __init__(self) -> None:
        self.heard: list = []

    def on_event(self, agent, event, name) -> None:
        self.heard.append(repr((agent, event, name)))  # repr: some fields may be NaN


class TickOnly:
    def on_tick(self, world) -> None:
        pass


def _run(listen_from_start: bool):
    w = build_world(load("bar-crowd", agents=10, seed=1), record=False, score_events=False, threads=1)
    early = Ear()
    if listen_from_start:
        w.add_listener(early)
    w.add_listener(TickOnly())  # hears no events: the segment events stay unmade
    logs = [a.memory.events for a in w.agents.values()]
    skipping = all(not log.segments_wanted() for log in logs)
    w.run(1.5)
    late = Ear()
    w.add_listener(late)
    assert all(log.segments_wanted() for log in logs)
    w.run(1.5)
    summary = json.dumps(w.summary(), sort_keys=True)
    w.close()
    return early.heard, late.heard, summary, skipping


def test_listeners_hear_the_same_events_with_and_without_the_shortcut():
    early, late, summary, skipping = _run(True)
    _, late2, summary2, skipping2 = _run(False)
    assert not skipping and skipping2
    assert late2 == late  # the same events, fields and order, from the moment it listens
    assert early[-len(late) :] == late and len(early) > len(late) > 10
    assert sum("/" in h for h in late) > 3  # body segments ("agent3/hand_r") among them
    assert summary2 == summary  # the run itself is the same


def test_removing_the_last_ear_mutes_the_segments_again():
    """A listener heard events for a while and left: the logs skip the segment events again, and
    the run (summary.json) is the same as one nobody listened to."""

    def run(listen: bool):
        w = build_world(load("bar-crowd", agents=8, seed=2), record=False, score_events=False, threads=1)
        logs = [a.memory.events for a in w.agents.values()]
        ear = Ear()
        if listen:
            w.add_listener(ear)
            assert all(log.segments_wanted() for log in logs)
        w.run(1.0)
        if listen:
            w.remove_listener(ear)
        muted = all(not log.segments_wanted() for log in logs)
        w.run(1.0)
        out = json.dumps(w.summary(), sort_keys=True)
        w.close()
        return out, muted, len(ear.heard)

    listened, muted, heard = run(True)
    quiet, muted2, _ = run(False)
    assert muted and muted2 and heard > 10
    assert listened == quiet
