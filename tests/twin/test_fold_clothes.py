"""The fold_clothes task: its garment mesh, the scene, the rubric on constructed garment
states (flat, each fold, tolerances, held, moving), seeded placement, and the expert's
first plan."""

import math

import mujoco
import numpy as np
import pytest

import twin
from twin import scene
from twin.tasks.fold_clothes import ClothesParams
from twin.tasks.fold_clothes_scorer import SUBGOALS, ClothesRubric, ClothesScorer
from twin.tasks.garment import GarmentMesh, TShirt, make_mesh

R = 0.004  # vertex radius
CENTER = np.array([0.0, 0.5])


# --- the mesh ------------------------------------------------------------------------------


def test_mesh_counts_and_outline():
    mesh = make_mesh()
    s = mesh.shape
    body = (s.body_cols + 1) * (s.body_rows + 1)
    sleeves = 2 * s.sleeve_cols * (s.sleeve_rows + 1)
    assert len(mesh.vertices) == body + sleeves == 105
    cells = s.body_cols * s.body_rows + 2 * s.sleeve_cols * s.sleeve_rows
    assert len(mesh.triangles) == 2 * cells
    assert np.count_nonzero(mesh.part == GarmentMesh.BODY) == body
    assert np.count_nonzero(mesh.part == GarmentMesh.LEFT_SLEEVE) == sleeves // 2
    u, v = mesh.vertices[:, 0], mesh.vertices[:, 1]
    assert u.min() == pytest.approx(-(s.width / 2 + s.sleeve_length))
    assert v.min() == pytest.approx(-s.length / 2) and v.max() == pytest.approx(s.length / 2)
    # sleeves hang from the shoulders only
    assert v[mesh.part != GarmentMesh.BODY].min() == pytest.approx(
        s.length / 2 - s.sleeve_rows * s.cell)


def test_mesh_is_connected_uses_every_vertex_and_is_consistently_oriented():
    mesh = make_mesh()
    tri = mesh.triangles
    assert set(np.unique(tri)) == set(range(len(mesh.vertices)))
    parent = list(range(len(mesh.vertices)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b, c in tri:
        for x, y in ((a, b), (b, c)):
            parent[root(x)] = root(y)
    assert len({root(i) for i in range(len(parent))}) == 1
    p = mesh.vertices[:, :2]
    e1, e2 = p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert np.all(area > 0)  # all counter-clockwise, none degenerate
    assert area.sum() == pytest.approx(
        mesh.shape.width * mesh.shape.length
        + 2 * mesh.shape.sleeve_length * mesh.shape.sleeve_rows * mesh.shape.cell)


def test_mesh_is_mirror_symmetric():
    mesh = make_mesh()
    m = mesh.mirror()
    assert np.allclose(mesh.vertices[m], mesh.vertices * [-1, 1, 1])
    assert sorted(mesh.part[m].tolist()) == sorted(mesh.part.tolist())
    mirrored = {tuple(sorted(m[t])) for t in mesh.triangles}
    assert mirrored == {tuple(sorted(t)) for t in mesh.triangles}


@pytest.mark.parametrize(
    "fields, match",
    [({"body_cols": 7}, "body_cols"), ({"body_rows": 6}, "body_rows"),
     ({"sleeve_cols": 5}, "sleeve_cols"), ({"cell": 0.2}, "cell")],
)
def test_bad_garment_shapes_are_one_line_errors(fields, match):
    with pytest.raises(ValueError, match=match) as e:
        TShirt(**fields)
    assert "\n" not in str(e.value)


# --- constructed states --------------------------------------------------------------------


def local_layout(mesh, z=R):
    return mesh.vertices + [0.0, 0.0, z]


def to_world(local, dx=0.0, dy=0.0, yaw=0.0):
    c, s = math.cos(yaw), math.sin(yaw)
    out = local.copy()
    out[:, 0] = CENTER[0] + dx + c * local[:, 0] - s * local[:, 1]
    out[:, 1] = CENTER[1] + dy + s * local[:, 0] + c * local[:, 1]
    return out


def fold_sleeve(mesh, local, side):
    """The sleeve on `side` (-1 left, +1 right) mirrored about its seam, one layer up."""
    v = local.copy()
    part = GarmentMesh.LEFT_SLEEVE if side < 0 else GarmentMesh.RIGHT_SLEEVE
    k = mesh.part == part
    v[k, 0] = side * mesh.shape.width - v[k, 0]
    v[k, 2] += 2 * R
    return v


def first_fold(mesh, local):
    v = local.copy()
    k = (mesh.part == GarmentMesh.BODY) & (v[:, 1] < -1e-9)
    v[k, 1] = -v[k, 1]
    v[k, 2] += 4 * R  # over the body and a sleeve
    return v


def second_fold(mesh, local):
    """After the first fold: the packet's near half over v = L/4."""
    v = local.copy()
    line = mesh.shape.length / 4
    k = (mesh.part == GarmentMesh.BODY) & (v[:, 1] < line - 1e-9)
    v[k, 1] = 2 * line - v[k, 1]
    v[k, 2] += 8 * R
    return v


def scorer_for(mesh, flat):
    s = ClothesScorer(mesh, R)
    s.reset(flat)
    return s


def judge(s, v, held=False, speed=0.0, t=0.0):
    vel = np.zeros_like(v)
    vel[0, 0] = speed
    s.update(t, v, vel, held)
    return s


@pytest.mark.parametrize("yaw", [0.0, 0.12])
def test_flat_garment_scores_zero_and_each_fold_scores_its_subgoal(yaw):
    mesh = make_mesh()
    flat_local = local_layout(mesh)
    s = scorer_for(mesh, to_world(flat_local, 0.01, -0.015, yaw))
    judge(s, to_world(flat_local, 0.01, -0.015, yaw))
    assert s.score == 0 and s.subgoals == dict.fromkeys(SUBGOALS, False)
    steps = [
        (fold_sleeve(mesh, flat_local, -1), {"left_sleeve"}),
        (fold_sleeve(mesh, fold_sleeve(mesh, flat_local, -1), 1), {"left_sleeve", "right_sleeve"}),
    ]
    sleeves = steps[-1][0]
    steps.append((first_fold(mesh, sleeves), {"left_sleeve", "right_sleeve", "first_fold"}))
    steps.append((second_fold(mesh, steps[-1][0]), set(SUBGOALS)))
    for state, expected in steps:
        judge(s, to_world(state, 0.01, -0.015, yaw))
        assert {k for k, v in s.subgoals.items() if v} == expected, s.summary()
    assert s.score == 100
    m = s.summary()
    assert m["second_fold_dist"] < 1e-6 and m["held"] == 0.0
    assert m["left_sleeve_tol"] == pytest.approx(0.4 * mesh.shape.sleeve_length, abs=1e-4)
    assert m["first_fold_tol"] == pytest.approx(0.15 * mesh.shape.length, abs=1e-4)


def test_latched_subgoals_stay_but_the_last_fold_must_hold():
    mesh = make_mesh()
    flat = local_layout(mesh)
    s = scorer_for(mesh, to_world(flat))
    sleeves = fold_sleeve(mesh, fold_sleeve(mesh, flat, -1), 1)
    done = second_fold(mesh, first_fold(mesh, sleeves))
    judge(s, to_world(done))  # the finished garment shows every fold (its hem is on top)
    assert s.score == 100
    judge(s, to_world(flat))  # unfolded again: the latched ones stay, the last does not
    assert s.subgoals == {"left_sleeve": True, "right_sleeve": True, "first_fold": True,
                          "second_fold": False}
    assert s.score == 75


def test_sleeve_tolerance_is_respected():
    mesh = make_mesh()
    flat = local_layout(mesh)
    tol = ClothesRubric().sleeve_frac * mesh.shape.sleeve_length
    k = mesh.part == GarmentMesh.LEFT_SLEEVE
    for shift, ok in ((0.9 * tol, True), (1.1 * tol, False)):
        v = fold_sleeve(mesh, flat, -1)
        v[k, 1] += shift  # the whole sleeve laid a little off its mirror image
        s = judge(scorer_for(mesh, to_world(flat)), to_world(v))
        assert s.subgoals["left_sleeve"] is ok, (shift, s.summary())
        assert s.summary()["left_sleeve_dist"] == pytest.approx(shift, abs=1e-4)


def test_first_fold_tolerance_and_layering():
    mesh = make_mesh()
    flat = local_layout(mesh)
    tol = ClothesRubric().fold_frac * mesh.shape.length
    k = (mesh.part == GarmentMesh.BODY) & (flat[:, 1] < -1e-9)
    for shift, ok in ((0.9 * tol, True), (1.1 * tol, False)):
        v = first_fold(mesh, flat)
        v[k, 0] += shift
        assert judge(scorer_for(mesh, to_world(flat)), to_world(v)).subgoals["first_fold"] is ok
    v = first_fold(mesh, flat)
    v[k, 2] = R  # in place but under the top half: not layered, not a fold
    s = judge(scorer_for(mesh, to_world(flat)), to_world(v))
    assert not s.subgoals["first_fold"] and s.summary()["first_fold_layered"] == 0.0


def test_held_or_moving_garment_does_not_count():
    mesh = make_mesh()
    flat = local_layout(mesh)
    v = to_world(fold_sleeve(mesh, flat, -1))
    assert not judge(scorer_for(mesh, to_world(flat)), v, held=True).subgoals["left_sleeve"]
    assert not judge(scorer_for(mesh, to_world(flat)), v, speed=0.05).subgoals["left_sleeve"]
    assert judge(scorer_for(mesh, to_world(flat)), v, speed=0.01).subgoals["left_sleeve"]


def test_scorer_checks_its_input():
    mesh = make_mesh()
    with pytest.raises(ValueError, match="flat garment"):
        ClothesScorer(mesh, R).update(0.0, np.zeros((105, 3)), np.zeros((105, 3)), False)
    with pytest.raises(ValueError, match="shape"):
        scorer_for(mesh, to_world(local_layout(mesh))).update(
            0.0, np.zeros((10, 3)), np.zeros((10, 3)), False)
    with pytest.raises(ValueError, match="sleeve_frac"):
        ClothesRubric(sleeve_frac=3.0)


# --- in the world --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def world():
    w = twin.make_world("fold_clothes", render=None, seed=0)
    yield w
    w.close()


def test_scene_compiles_with_the_garment_flat_on_the_table(world):
    m, task = world.model, world.task
    assert m.nflex == 1 and m.nflexvert == len(task.mesh.vertices)
    assert task.prompt == "fold the t-shirt"
    world.advance(0.3)
    v = world.ground_truth()["cloth/vertices"]
    assert np.all(np.abs(v[:, 2] - R) < 0.003)  # resting flat, one layer
    assert world.score().score == 0 and not world.task.held(world.data)


def test_world_scores_constructed_states(world):
    world.reset(4)
    m, d, task = world.model, world.data, world.task
    flat = world.ground_truth()["cloth/flat_vertices"]
    local = local_layout(task.mesh, flat[0, 2])
    assert np.allclose(to_world(local, *_placement(flat, task.mesh)), flat, atol=1e-9)
    states = [fold_sleeve(task.mesh, local, -1)]
    states.append(fold_sleeve(task.mesh, states[-1], 1))
    states.append(first_fold(task.mesh, states[-1]))
    states.append(second_fold(task.mesh, states[-1]))
    for k, state in enumerate(states):
        task.place(d, to_world(state, *_placement(flat, task.mesh)))
        d.time = 0.02 * k
        mujoco.mj_forward(m, d)
        task.update(m, d)
        assert world.score().score == 25 * (k + 1), world.score().measures
    score = world.score()
    assert score.success and set(score.subgoals) == set(SUBGOALS)
    assert {"left_sleeve_dist", "second_fold_tol", "max_speed", "held"} <= set(score.measures)
    gt = world.ground_truth()
    assert gt["task/subgoals"].tolist() == [True] * 4 and gt["garment/part"].shape == (105,)


def _placement(flat, mesh):
    """(dx, dy, yaw) of a laid-out garment, from two of its vertices."""
    s = mesh.shape
    a, b = flat[mesh.index(0, s.body_rows)], flat[mesh.index(s.cols, s.body_rows)]
    yaw = math.atan2(b[1] - a[1], b[0] - a[0])
    centre = flat[mesh.part == GarmentMesh.BODY, :2].mean(axis=0)
    return centre[0] - CENTER[0], centre[1] - CENTER[1], yaw


def test_same_seed_same_layout_and_seeds_differ(world):
    world.reset(7)
    a = world.ground_truth()["cloth/flat_vertices"]
    world.reset(7)
    b = world.ground_truth()["cloth/flat_vertices"]
    world.reset(8)
    c = world.ground_truth()["cloth/flat_vertices"]
    assert np.array_equal(a, b) and not np.allclose(a, c)
    p = ClothesParams()
    dx, dy, yaw = _placement(a, world.task.mesh)
    assert abs(dx) <= p.jitter_xy and abs(dy) <= p.jitter_xy and abs(yaw) <= p.jitter_yaw


def test_bad_params_are_one_line_errors():
    with pytest.raises(ValueError, match="friction"):
        ClothesParams(friction=9.0)
    with pytest.raises(ValueError, match="radius"):
        ClothesParams(radius=0.02)


def test_expert_plans_a_smooth_first_fold(world):
    world.reset(3)
    expert = world.expert()
    expert.reset()
    chunk = expert.infer({}, horizon=17, dt=0.02)["actions"]
    assert chunk.shape == (17, 14) and chunk.dtype == np.float32
    assert np.allclose(chunk[0], world.qpos14(), atol=1e-6)
    plan = expert._plans[0]
    assert plan.max_speed()[list(scene.ARM_INDICES)].max() <= expert.motion.max_joint_speed + 0.05
    assert expert.end_time == pytest.approx(world.time + expert.motion.total)


def _arm_geoms(model: mujoco.MjModel, prefix: str) -> list[int]:
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, prefix)
    out = []
    for g in range(model.ngeom):
        b = model.geom_bodyid[g]
        while b > 0 and b != root:
            b = model.body_parentid[b]
        if b == root and model.geom_contype[g]:
            out.append(g)
    return out


def test_sleeve_plan_keeps_the_arms_apart(world):
    """The stack's executor keeps the arms 3 cm apart (executor.limits.collision
    .min_distance) and pushes them off their plans inside that: the sleeves' plan, in
    which both grippers work near the middle in turn, must stay clear of it (a 2.2 s
    stagger or a 10 cm back-out put the gripper bars within 0-2 cm, or through each
    other)."""
    world.reset(3)
    expert = world.expert()
    expert.reset()
    expert.infer({}, horizon=17, dt=0.02)
    plan = expert._plans[0]
    model = expert.planner.model
    data = mujoco.MjData(model)
    left, right = (_arm_geoms(model, p) for p in scene.ARM_PREFIXES)
    nearest = math.inf
    for q in plan.q[::5]:
        data.qpos[:] = expert.planner._qfull(q)
        mujoco.mj_kinematics(model, data)
        nearest = min(nearest, *(mujoco.mj_geomDistance(model, data, a, b, 0.2, None)
                                 for a in left for b in right))
    assert nearest >= 0.04


def test_re_lay_drags_only_a_crease_end_left_short(world):
    """After the second fold the expert reads the garment with the scorer's own measure: a
    folded packet needs nothing (both arms stay still); where the moved rows (the crease
    and its neighbours) left of the middle fell back 6 cm (the crease edge 2.7 cm off), the
    crease is pinched where it lies and dragged onto the targets (a little past) by the
    left arm alone."""
    world.reset(4)
    task = world.task
    mesh, s = task.mesh, task.mesh.shape
    flat = world.ground_truth()["cloth/flat_vertices"]
    local = local_layout(mesh, flat[0, 2])
    folded = second_fold(mesh, first_fold(mesh, fold_sleeve(mesh, fold_sleeve(mesh, local, -1), 1)))
    expert = world.expert()
    starts = expert.planner.pinch_poses(world.qpos14())
    place = _placement(flat, mesh)
    assert expert._re_lay(to_world(folded, *place), starts) is None

    short = folded.copy()
    c = s.sleeve_cols + 1  # the left arm's crease column
    r = s.body_rows // 2
    k = (mesh.col < s.cols // 2) & (abs(mesh.row - r) <= 1) & (mesh.part == GarmentMesh.BODY)
    short[k, 1] -= 0.06
    verts = to_world(short, *place)
    left, right = expert._re_lay(verts, starts)
    assert len(right.segments) == 1 and np.allclose(right.p, starts[1][0])  # still
    crease = verts[mesh.index(c, s.body_rows // 2)]
    grasp = left.segments[1].p1  # after the approach and the descent
    assert np.linalg.norm(grasp[:2] - crease[:2]) < 1e-6
    along = np.array([-math.sin(place[2]), math.cos(place[2])])  # hem to shoulders
    released = next(seg for seg in left.segments if seg.g1 > seg.g0).p0  # opening
    moved = released[:2] - grasp[:2]
    mean_off = 0.06 * 4 / 5  # four of the half's five columns fell back
    assert np.dot(moved, along) == pytest.approx(mean_off + expert.motion.re_lay_offset, abs=1e-3)
    assert abs(along[0] * moved[1] - along[1] * moved[0]) < 1e-3  # straight along the fold


def test_sleeve_redo_moves_only_a_sleeve_left_off(world):
    """After the sleeves the expert reads the garment: a folded or latched sleeve needs
    nothing (no time either); a left sleeve whose tip lies 4 cm short over the body is
    pinched at its tip and dragged onto its mirror image by the left arm alone; one fallen
    back flat is folded again (a carry along an arc, up over the seam)."""
    world.reset(4)
    mesh, s = world.task.mesh, world.task.mesh.shape
    flat = world.ground_truth()["cloth/flat_vertices"]
    local = local_layout(mesh, flat[0, 2])
    place = _placement(flat, mesh)
    both = fold_sleeve(mesh, fold_sleeve(mesh, local, -1), 1)
    expert = world.expert()
    starts = expert.planner.pinch_poses(world.qpos14())
    for arm in (0, 1):
        assert expert._sleeve_redo(to_world(both, *place), starts, arm) is None

    short = both.copy()
    k = mesh.part == GarmentMesh.LEFT_SLEEVE
    short[k, 0] -= 0.04  # back toward the left seam, still over the body
    verts = to_world(short, *place)
    assert expert._sleeve_redo(verts, starts, 1) is None  # the right sleeve is in place
    left, right = expert._sleeve_redo(verts, starts, 0)
    assert len(right.segments) == 1 and np.allclose(right.p, starts[1][0])  # still
    r = s.body_rows - s.sleeve_rows / 2
    tip = expert._vertex(verts, 0, r)
    grasp = left.segments[1].p1
    assert np.linalg.norm(grasp[:2] - tip[:2]) < 1e-6
    released = next(seg for seg in left.segments if seg.g1 > seg.g0).p0
    target = to_world(both, *place)[mesh.index(0, round(r))]
    assert np.linalg.norm(released[:2] - (tip[:2] + 0.04 * _u_axis(flat, mesh))) < 2e-3
    assert abs(np.dot(released[:2] - target[:2], _u_axis(flat, mesh))) < 2e-3

    world.task.scorer.done["left_sleeve"] = True  # latched: scored whatever happens now
    assert expert._sleeve_redo(verts, starts, 0) is None
    world.reset(4)
    fallen = fold_sleeve(mesh, local, 1)  # the left sleeve still flat
    left, _ = expert._sleeve_redo(to_world(fallen, *place), starts, 0)
    assert any(seg.arc is not None for seg in left.segments)


def _u_axis(flat, mesh):
    s = mesh.shape
    u = flat[mesh.index(s.cols, s.body_rows), :2] - flat[mesh.index(0, s.body_rows), :2]
    return u / np.linalg.norm(u)
