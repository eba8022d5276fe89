"""A flex cloth's contact with the table through its vertices, not its elements.

A 2D flex touches a box with every element, one contact at each of the triangle's three
corners: a cloth lying flat on the table puts about 4.7 coincident contacts on each vertex
(the fold's 9 x 9 cloth: 384 contacts, 1152 of the solver's 1378 rows). One sphere per
vertex, of the flex's radius, touches the table once at the same point: 81 contacts,
469 rows, the fold's physics step ~1.3x cheaper (twin/README.md, "Physics step").

What stays the same: the flex's elements still touch the fingers, the arms and each other
(self-collision); the sphere has no mass and is not drawn (group 3); its contact takes the
parameters a flex-table contact mixed to (solref and solimp averaged by solmix, the larger
friction), and its impedance is that of the vertex's n coincident contacts in parallel (n
contacts of impedance d are as soft as one of d' with (1-d')/d' = (1-d)/(n d)), so a
vertex sinks and creeps under the same load as before.
"""

from __future__ import annotations

import mujoco
import numpy as np

RIGID_BIT = 1  # arms, table and rigid task objects: MJCF's default contype / conaffinity
ELEMENT_BIT = 2  # the flex's elements: the arms (and itself), no longer the table
VERTEX_BIT = 4  # the vertices' spheres: the table only
TABLE_CONTACT_MODES = ("vertex", "element")


def parallel_impedance(d: float, n: int) -> float:
    """The impedance of one contact as soft as n contacts of impedance d side by side."""
    return n * d / (1.0 - d + n * d)


def touch_table_by_vertex(spec: mujoco.MjSpec, flex: mujoco.MjsFlex, table: str = "table") -> None:
    """Move `flex`'s contact with geom `table` from its elements to one sphere per vertex
    (call after the flex and the arms are in `spec`)."""
    tab = spec.geom(table)
    tab.conaffinity |= VERTEX_BIT
    for g in spec.geoms:  # everything that touched the cloth still does, through its elements
        if g.name != table and g.conaffinity & RIGID_BIT:
            g.conaffinity |= ELEMENT_BIT
    flex.contype = flex.conaffinity = ELEMENT_BIT  # self-collision needs both bits
    n_vert = len(flex.vertbody)
    per_vertex = np.bincount(np.asarray(flex.elem).ravel(), minlength=n_vert)
    w = flex.solmix / (flex.solmix + tab.solmix)  # MuJoCo's mix of two geoms' parameters
    solref = w * np.asarray(flex.solref) + (1.0 - w) * np.asarray(tab.solref)
    solimp = w * np.asarray(flex.solimp) + (1.0 - w) * np.asarray(tab.solimp)
    friction = np.maximum(np.asarray(flex.friction), np.asarray(tab.friction))
    for k in range(n_vert):
        imp = solimp.copy()
        imp[:2] = [parallel_impedance(d, int(per_vertex[k])) for d in solimp[:2]]
        spec.body(flex.vertbody[k]).add_geom(
            name=f"{flex.name}_touch_{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[flex.radius, 0.0, 0.0],
            contype=VERTEX_BIT,
            conaffinity=0,
            condim=flex.condim,
            friction=friction.tolist(),
            priority=tab.priority + 1,  # its own parameters, not mixed again with the table's
            solref=solref.tolist(),
            solimp=imp.tolist(),
            mass=0.0,
            group=3,  # not drawn: the cameras show geom groups 0-2
            rgba=[0.0, 0.0, 0.0, 0.0],
        )
