"""Exact occlusion culling of the builtin renderer: the same images, bit for bit, as drawing every
object (``occlusion=False``), in a crowd and in scenes made to break it; and a mutant with a
negative margin that does break it (so the tests can see a wrong rule)."""

from __future__ import annotations

import numpy as np
import pytest

from eyehand.scenarios import build_world, load
from eyehand.scene import Scene
from eyehand.transforms import rot_axis_angle, rot_x, rot_z, transform
from eyehand.vision import Camera, raster
from eyehand.vision.lod import face_planes
from eyehand.vision.render import BuiltinRenderer


@pytest.fixture(scope="module")
def crowd():
    w = build_world(load("bar-crowd", agents=500, seed=0), record=False, threads=1)
    return w.scene


def _views(rng, n, lo, hi):
    """Random eyes over the crowd's floor at seated to standing height, any heading, pitch -40..10."""
    out = []
    for _ in range(n):
        p = (rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), rng.uniform(1.1, 1.7))
        R = rot_z(rng.uniform(-np.pi, np.pi)) @ rot_x(np.radians(rng.uniform(-40, 10)))
        out.append(transform(R, p))
    return out


def _same(a, b) -> bool:
    return a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()


def _pair(scene, eye, exclude=(), lod=False, camera=None):
    on = BuiltinRenderer(camera, lod=lod, occlusion=True)
    off = BuiltinRenderer(camera, lod=lod, occlusion=False)
    a = tuple(x.copy() for x in on.render(scene, eye, exclude))
    b = off.render(scene, eye, exclude)
    return a, b, on.objects_hidden


def test_crowd_views_are_bit_for_bit(crowd):
    """240 seeded views in a 500-agent crowd (level of detail on, as the world's eye, and off):
    ids and depth equal to the un-culled renderer's, while many objects are skipped."""
    P = crowd.poses[:, :3, 3]
    lo, hi = P[:, :2].min(axis=0), P[:, :2].max(axis=0)
    rng = np.random.default_rng(500)
    views = _views(rng, 240, lo, hi)
    hidden = drawn = 0
    for lod in (True, False):
        on = BuiltinRenderer(lod=lod, occlusion=True)
        off = BuiltinRenderer(lod=lod, occlusion=False)
        for k, eye in enumerate(views if lod else views[:60]):
            a = tuple(x.copy() for x in on.render(crowd, eye))
            b = off.render(crowd, eye)
            assert _same(a, b), (lod, k)
            assert on.objects_drawn + on.objects_hidden == off.objects_drawn
            hidden += on.objects_hidden
            drawn += off.objects_drawn
    print(f"hidden {hidden} of {drawn} objects drawn without culling")
    assert hidden > 0.05 * drawn  # the rule did skip objects


def test_agents_own_eyes_are_bit_for_bit():
    """The world's own looks (each agent's eye, its head excluded) after the crowd has moved."""
    w = build_world(load("bar-crowd", agents=150, seed=3), record=False, score_events=False, threads=1)
    w.run(0.5)
    cam = w.eyes.renderer.camera
    on = BuiltinRenderer(cam, lod=True, occlusion=True)
    off = BuiltinRenderer(cam, lod=True, occlusion=False)
    hidden = 0
    for a in w.agents.values():
        x = tuple(v.copy() for v in on.render(w.scene, a.state.eye2world, (a.head_id,)))
        assert _same(x, off.render(w.scene, a.state.eye2world, (a.head_id,)))
        hidden += on.objects_hidden
    assert hidden > 0


def _wall_scene(rng, gap_rel, order_wall_first=True, n=60):
    """A wall 3 m ahead (its front face at y = 3 - 0.05) and small objects just behind or in
    front of that plane by ``gap_rel`` (relative), some of them touching it, some off screen."""
    s = Scene()
    y_wall = 3.0
    wall = dict(extents=(40.0, 0.1, 30.0), T=transform(t=(0.0, y_wall, 0.0)))
    front = y_wall - 0.05
    if order_wall_first:
        s.add_box(wall["extents"], wall["T"])
    for _ in range(n):
        kind = rng.integers(4)
        r = rng.uniform(0.02, 0.3)
        x, z = rng.uniform(-6, 6), rng.uniform(-4.5, 4.5)  # some beyond the image, in the guard band
        y_near = front * (1.0 + gap_rel * rng.choice([-1.0, 0.0, 1.0, 3.0]))
        R = rot_axis_angle(rng.normal(size=3), rng.uniform(0, np.pi))
        if kind == 0:
            s.add_sphere(r, transform(t=(x, y_near + r, z)))
        elif kind == 1:
            # a box with its front face in a plane at y_near (coplanar with the wall when gap 0)
            s.add_box((r, 2 * r, r), transform(t=(x, y_near + r, z)))
        elif kind == 2:
            s.add_capsule((0, 0, -r), (0, 0, r), 0.3 * r, transform(R, (x, y_near + 1.5 * r, z)))
        else:
            s.add_cylinder(0.4 * r, r, transform(R, (x, y_near + r, z)))
    if not order_wall_first:
        s.add_box(wall["extents"], wall["T"])
    return s


@pytest.mark.parametrize("gap_rel", [0.0, 1e-7, 1e-6, 1e-5, 2e-5, 1e-4, 1e-2])
@pytest.mark.parametrize("wall_first", [True, False])
def test_objects_at_and_near_an_occluders_depth(gap_rel, wall_first):
    """Objects exactly at the wall's depth (coplanar faces: the tie goes to the earlier slot),
    within the margin of it, just beyond it; the wall drawn before or after them; partly off
    screen; with and without level of detail."""
    rng = np.random.default_rng(int(gap_rel * 1e7) + 17 * wall_first)
    s = _wall_scene(rng, gap_rel, wall_first)
    for lod in (False, True):
        for k in range(4):
            eye = transform(rot_z(rng.uniform(-0.3, 0.3)) @ rot_x(rng.uniform(-0.2, 0.2)), (0, 0, 0))
            a, b, _ = _pair(s, eye, lod=lod)
            assert _same(a, b), (gap_rel, wall_first, lod, k)


def test_the_rule_does_cull_behind_a_wall():
    """Objects well behind a wall drawn first are skipped; drawn first themselves, they are not."""
    rng = np.random.default_rng(1)
    s = _wall_scene(rng, 0.05, True)
    a, b, hidden = _pair(s, np.eye(4))
    assert _same(a, b) and hidden > 10
    s2 = _wall_scene(np.random.default_rng(1), 0.05, False)
    a, b, hidden2 = _pair(s2, np.eye(4))
    assert _same(a, b) and hidden2 == 0  # nothing drawn yet when they come (slot order is kept)


def test_near_plane_and_guard_band():
    """A near occluder crossing the near plane and the guard band (clipped: it occludes but is
    never tested), objects behind it crossing the near plane, partly off screen, in the guard band,
    beyond it."""
    rng = np.random.default_rng(7)
    s = Scene()
    s.add_box((30.0, 0.2, 20.0), transform(t=(0.0, 0.12, 0.0)))  # from 0.02 (before near) to 0.22 m
    for _ in range(80):
        y = rng.uniform(0.0, 3.0)
        s.add_sphere(rng.uniform(0.01, 0.5), transform(t=(rng.uniform(-20, 20), y, rng.uniform(-15, 15))))
    for lod in (False, True):
        a, b, hidden = _pair(s, np.eye(4), lod=lod)
        assert _same(a, b)
    s2 = Scene()
    s2.add_box((30.0, 0.2, 20.0), transform(t=(0.0, 1.0, 0.0)))
    for _ in range(80):
        p = (rng.uniform(-3, 3), rng.uniform(1.2, 4), rng.uniform(-2, 2))
        s2.add_sphere(rng.uniform(0.01, 0.3), transform(t=p))
    a, b, hidden = _pair(s2, np.eye(4))
    assert _same(a, b) and hidden > 20


def test_random_clutter_behind_and_among_occluders():
    """Seeded random clutter: large boxes and spheres near the eye, many objects around and behind
    them at random depths and poses, random eyes; every image equal with and without culling."""
    hidden = 0
    for seed in range(30):
        rng = np.random.default_rng(seed)
        s = Scene()
        for _ in range(rng.integers(3, 8)):
            T = transform(
                rot_axis_angle(rng.normal(size=3), rng.uniform(0, np.pi)), rng.uniform([-1, 0.6, -1], [1, 2, 1])
            )
            if rng.random() < 0.5:
                s.add_box(rng.uniform(0.3, 1.5, size=3), T)
            else:
                s.add_sphere(rng.uniform(0.2, 0.7), T)
        for _ in range(120):
            T = transform(
                rot_axis_angle(rng.normal(size=3), rng.uniform(0, np.pi)), rng.uniform([-4, 0.3, -3], [4, 8, 3])
            )
            k = rng.integers(3)
            if k == 0:
                s.add_box(rng.uniform(0.02, 0.4, size=3), T)
            elif k == 1:
                s.add_capsule((0, 0, 0), (0, 0, rng.uniform(0.05, 0.5)), rng.uniform(0.01, 0.1), T)
            else:
                s.add_sphere(rng.uniform(0.01, 0.3), T)
        eye = transform(rot_z(rng.uniform(-0.4, 0.4)) @ rot_x(rng.uniform(-0.3, 0.3)), rng.uniform(-0.2, 0.2, 3))
        for lod in (False, True):
            a, b, h = _pair(s, eye, lod=lod)
            assert _same(a, b), (seed, lod)
            hidden += h
    assert hidden > 100


def test_a_negative_margin_breaks_the_images(monkeypatch):
    """Mutant: with the margin negative, objects a little in front of the wall count as hidden and
    the images differ; the true margin keeps them equal on the same scenes."""
    monkeypatch.setattr(raster, "OCCLUSION_MARGIN", -0.02)
    differ = 0
    for seed in range(6):
        s = _wall_scene(np.random.default_rng(seed), 0.004, True)
        a, b, _ = _pair(s, np.eye(4))
        differ += not _same(a, b)
    assert differ > 0
    monkeypatch.undo()  # the true margin
    for seed in range(6):
        s = _wall_scene(np.random.default_rng(seed), 0.004, True)
        a, b, _ = _pair(s, np.eye(4))
        assert _same(a, b)


def test_face_planes_and_degenerate_faces():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [1e-9, 1e-9, 0.0]], float)
    F = np.array([[0, 1, 2], [0, 1, 3], [0, 3, 4]], np.int32)  # a good face, a line, a needle
    P = face_planes(V, F)
    np.testing.assert_allclose(P[0], [0, 0, 1, 0], atol=1e-15)
    assert not P[1].any() and not P[2].any()  # zero rows: never pass the plane check


def test_occlusion_flag_must_be_a_bool():
    with pytest.raises(ValueError, match="occlusion"):
        BuiltinRenderer(Camera(), occlusion=1)
