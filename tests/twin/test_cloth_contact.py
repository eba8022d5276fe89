"""The fold cloth's table contact through its vertices (twin/tasks/cloth_contact.py): one
contact per vertex where the triangles put several, the same resting cloth and pixels, and
the fingers still touching the elements."""

import mujoco
import numpy as np
import pytest

import twin
from twin.tasks.cloth_contact import parallel_impedance
from twin.tasks.fold import FoldParams

SEED = 3


def world(mode, render=None):
    return twin.make_world(
        "fold", FoldParams(table_contact=mode), render=render, physics_dt=0.005, seed=SEED
    )


def table_contacts(w):
    """(flex-table contacts, vertex-sphere-table contacts) in the present state."""
    m, d = w.model, w.data
    table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
    con = d.contact
    on_table = (con.geom == table).any(axis=1)
    by_flex = on_table & (con.flex >= 0).any(axis=1)
    by_sphere = on_table & (con.flex < 0).all(axis=1)
    return int(by_flex.sum()), int(by_sphere.sum())


def test_parallel_impedance_is_as_soft_as_n_contacts():
    assert parallel_impedance(0.9, 1) == pytest.approx(0.9)
    for d, n in ((0.925, 6), (0.97, 2)):
        e = parallel_impedance(d, n)
        assert (1 - e) / e == pytest.approx((1 - d) / (d * n))
        assert d < e < 1


def test_a_resting_cloth_touches_the_table_once_per_vertex():
    vertex, element = world("vertex"), world("element")
    for w in (vertex, element):
        w.advance(0.3, score=False)
    n = vertex.task.cloth.vnum
    assert table_contacts(vertex) == (0, n)
    flex_on_table, _ = table_contacts(element)
    assert flex_on_table > 4 * n  # every triangle's three corners
    assert vertex.data.nefc < element.data.nefc / 2
    # the same cloth at rest: heights within a fraction of a millimetre, no sliding
    dv = vertex.task.vertices(vertex.data) - element.task.vertices(element.data)
    assert np.abs(dv[:, :2]).max() < 1e-4
    assert np.abs(dv[:, 2]).max() < 3e-4
    assert np.abs(vertex.task.velocities(vertex.data)).max() < 0.01


def test_the_spheres_add_no_mass_and_are_not_drawn():
    cfg = twin.RenderConfig(width=64, height=48, depth=True)
    vertex, element = world("vertex", cfg), world("element", cfg)
    try:
        nb = element.model.nbody
        assert np.array_equal(vertex.model.body_mass[:nb], element.model.body_mass)
        assert np.array_equal(vertex.model.body_inertia[:nb], element.model.body_inertia)
        a, b = vertex.render(), element.render()
        for cam in a:
            assert np.array_equal(a[cam][0], b[cam][0])
            assert np.array_equal(a[cam][1], b[cam][1])
    finally:
        vertex.close()
        element.close()


def test_a_finger_pressed_into_the_cloth_touches_its_elements():
    w = world("vertex")
    m, d = w.model, w.data
    w.advance(0.1, score=False)
    # the cloth, moved up around a finger geom: the finger must meet the flex, not pass
    finger = w.task.cloth.finger_geoms[0]
    tip = d.geom_xpos[finger]
    v = w.task.vertices(d)
    v[:, :2] += tip[:2] - v[:, :2].mean(axis=0)
    v[:, 2] = tip[2]
    w.task.place(d, v)
    mujoco.mj_forward(m, d)
    assert w.task.held(d)


def test_an_unknown_table_contact_is_one_clear_line():
    with pytest.raises(ValueError, match=r"table_contact 'corner': give vertex or element"):
        FoldParams(table_contact="corner")
