"""The fold task: its rubric on constructed cloth states, seeded determinism, the params'
checks, and a smoke test of the scripted expert's grasp."""

import mujoco
import numpy as np
import pytest

import twin
from twin.tasks.fold import FoldParams
from twin.tasks.fold_scorer import FoldScorer, convex_hull_area

N = 9
R = 0.004  # vertex radius
SIDE = 0.2


def flat_grid(nx=N, ny=N, side=SIDE, depth=SIDE, z=R, x0=0.0, y0=0.5):
    """Vertices of a flat cloth, k = i * ny + j (i along x, j from the near edge)."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = x0 - side / 2 + i * side / (nx - 1)
    y = y0 - depth / 2 + j * depth / (ny - 1)
    return np.stack([x, y, np.full_like(x, z)], axis=-1).reshape(-1, 3)


def folded_grid(nx=N, ny=N, side=SIDE, depth=SIDE):
    """The same cloth folded in half: the near half mirrored onto the far half, one layer up."""
    v = flat_grid(nx, ny, side, depth).reshape(nx, ny, 3)
    y_fold = v[0, ny // 2, 1]
    for j in range(ny // 2):
        v[:, j, 1] = 2 * y_fold - v[:, j, 1]
        v[:, j, 2] = 3 * R  # on top of the bottom layer (centres one diameter apart)
    return v.reshape(-1, 3)


def lifted_grid(height=0.06):
    """The near edge raised by two grippers: the near rows drawn up toward the fold line."""
    v = flat_grid().reshape(N, N, 3)
    for j, h in enumerate(np.linspace(height, 0.0, 4)):
        v[:, j, 2] = R + h
        v[:, j, 1] = v[:, 3, 1] - np.sqrt(max((3 - j) * SIDE / 8, 1e-9) ** 2 - h**2)
    return v.reshape(-1, 3)


def still(v):
    return np.zeros_like(v)


def scorer():
    s = FoldScorer(N, N, R)
    s.reset(flat_grid())
    return s


def run(s, states, t0=0.0, dt=0.02, held=False):
    t = t0
    for v in states:
        s.update(t, v, still(v), held)
        t += dt
    return t


def test_hull_area_of_a_square_and_of_a_line():
    xy = flat_grid()[:, :2]
    assert convex_hull_area(xy) == pytest.approx(SIDE * SIDE)
    assert convex_hull_area(np.array([[0, 0], [1, 1], [2, 2.0]])) == 0.0


def test_flat_cloth_scores_zero():
    s = scorer()
    run(s, [flat_grid()] * 20)
    assert s.score == 0 and s.subgoals == {"grasp_lift": False, "fold": False}
    assert s.measures.area_ratio == pytest.approx(1.0)


def test_folded_cloth_scores_fold():
    s = scorer()
    run(s, [folded_grid()] * 5)
    m = s.measures
    assert m.aligned() and m.layered == 1.0 and m.area_ratio == pytest.approx(0.5, abs=0.07)
    assert s.subgoals == {"grasp_lift": False, "fold": True} and s.score == 50


def test_lifted_edge_scores_fifty_and_latches():
    s = scorer()
    t = run(s, [lifted_grid()] * 15)  # 0.3 s held up
    assert s.subgoals == {"grasp_lift": True, "fold": False} and s.score == 50
    run(s, [flat_grid()] * 5, t0=t)  # dropped again: the lift stays scored
    assert s.grasp_lift and s.score == 50


def test_a_brief_lift_does_not_count():
    s = scorer()
    t = run(s, [lifted_grid()] * 5)  # 0.08 s: a falling edge, not a held one
    run(s, [flat_grid()] * 5, t0=t)
    t = run(s, [lifted_grid(height=0.02)] * 30, t0=t + 0.1)  # held, but too low
    assert not s.grasp_lift


def test_lift_then_fold_is_a_success():
    s = scorer()
    t = run(s, [lifted_grid()] * 15)
    run(s, [folded_grid()] * 5, t0=t)
    assert s.score == 100


@pytest.mark.parametrize(
    "spoil",
    [
        "shifted",  # top layer 5 cm off the bottom one
        "bunched",  # crumpled into a small patch
        "single_layer",  # the near half beside the far half, not on it
        "moving",
        "held",
    ],
)
def test_a_spoiled_fold_does_not_count(spoil):
    s = scorer()
    v = folded_grid().reshape(N, N, 3)
    vel, held = np.zeros_like(v), False
    if spoil == "shifted":
        v[:, : N // 2, 0] += 0.05
    elif spoil == "bunched":
        c = v.reshape(-1, 3).mean(axis=0)
        v[..., :2] = c[:2] + 0.3 * (v[..., :2] - c[:2])
    elif spoil == "single_layer":
        v[..., 2] = R
    elif spoil == "moving":
        vel[:, 0, 2] = 0.1
    else:
        held = True
    s.update(0.0, v.reshape(-1, 3), vel.reshape(-1, 3), held)
    assert not s.subgoals["fold"], s.measures


def test_tolerance_scales_with_cloth_size():
    big = FoldScorer(N, N, R)
    big.reset(flat_grid(side=0.3, depth=0.3))
    small = scorer()
    v = folded_grid(side=0.3, depth=0.3).reshape(N, N, 3)
    v[:, : N // 2, 1] += 0.035  # 3.5 cm: within 15% of 30 cm, not of 20 cm
    big.update(0.0, v.reshape(-1, 3), still(v.reshape(-1, 3)), False)
    assert big.subgoals["fold"]
    w = folded_grid().reshape(N, N, 3)
    w[:, : N // 2, 1] += 0.035
    small.update(0.0, w.reshape(-1, 3), still(w.reshape(-1, 3)), False)
    assert not small.subgoals["fold"]


def test_scorer_rejects_a_wrong_shape():
    with pytest.raises(ValueError, match="shape"):
        scorer().update(0.0, np.zeros((10, 3)), np.zeros((10, 3)), False)


# --- in the world --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fold_world():
    world = twin.make_world("fold", render=None, seed=0)
    yield world
    world.close()


def test_world_scores_constructed_states(fold_world):
    w = fold_world
    w.reset(0)
    m, d, task = w.model, w.data, w.task
    assert w.score().score == 0 and w.task.prompt
    flat = w.ground_truth()["cloth/flat_vertices"]
    centre = flat.mean(axis=0)
    for k in range(15):  # the near edge held up for 0.3 s
        task.place(d, lifted_grid() - [0, 0.5, 0] + [centre[0], centre[1], 0])
        d.time = 0.02 * k
        mujoco.mj_forward(m, d)
        task.update(m, d)
    assert w.score().subgoals == {"grasp_lift": True, "fold": False}
    # The laid-out cloth folded about its own middle row, one layer up.
    v = flat.reshape(N, N, 3).copy()
    for j in range(N // 2):
        v[:, j, :2] = v[:, N - 1 - j, :2]
        v[:, j, 2] += 2 * R
    task.place(d, v.reshape(-1, 3))
    mujoco.mj_forward(m, d)
    task.update(m, d)
    score = w.score()
    assert score.success and score.score == 100, task.scorer.measures
    # the score carries what the rubric measured, so a failed episode's summary says why
    ms = score.measures
    assert ms["corner_dist"] < 1e-6 and ms["held"] == 0.0 and ms["layered"] == 1.0
    assert ms["align_tol"] == pytest.approx(0.15 * 0.20) and 0.35 <= ms["area_ratio"] <= 0.65


def test_same_seed_same_cloth_and_seeds_differ():
    a = twin.make_world("fold", render=None, seed=7)
    b = twin.make_world("fold", render=None, seed=7)
    c = twin.make_world("fold", render=None, seed=8)
    target = twin.HOME_Q14.copy()
    target[[1, 8]] += 0.2  # move the arms a little while the cloth settles
    for w in (a, b):
        w.set_targets(target)
        for _ in range(10):
            w.advance(0.02)
    va, vb = a.ground_truth()["cloth/vertices"], b.ground_truth()["cloth/vertices"]
    assert np.array_equal(va, vb) and np.array_equal(a.qpos14(), b.qpos14())
    vc = c.ground_truth()["cloth/vertices"]
    assert np.abs(vc[:, :2] - a.ground_truth()["cloth/flat_vertices"][:, :2]).max() > 1e-3
    a.reset(7)
    assert np.array_equal(
        a.ground_truth()["cloth/flat_vertices"], b.ground_truth()["cloth/flat_vertices"]
    )


def test_cloth_lies_between_the_arms_within_the_jitter():
    p = FoldParams()
    for seed in range(5):
        w = twin.make_world("fold", render=None, seed=seed)
        v = w.ground_truth()["cloth/flat_vertices"]
        assert np.linalg.norm(v.mean(axis=0)[:2] - p.center) <= p.jitter_xy * np.sqrt(2) + 1e-9
        near = v.reshape(N, N, 3)[:, 0]
        yaw = np.arctan2(*(near[-1, :2] - near[0, :2])[::-1])
        assert abs(yaw) <= p.jitter_yaw + 1e-9


@pytest.mark.parametrize("grid", [9, 10])
def test_cloth_is_mirror_symmetric_and_its_corners_braced_alike(grid):
    """Every corner is the end of a diagonal (the grid flexcomp's one-way diagonals brace
    only two, and the others sag when carried); with an even number of cells the edges
    (from the compiled flex) map onto themselves under both mirrors of the grid."""
    w = twin.make_world("fold", params=FoldParams(grid=grid), render=None, seed=0)
    m = w.model
    f = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_FLEX, "cloth")
    edges = m.flex_edge[m.flex_edgeadr[f] : m.flex_edgeadr[f] + m.flex_edgenum[f]]
    w.close()
    ij = np.stack(np.divmod(edges, grid), axis=-1)  # (E, 2 ends, (i, j))

    def edge_set(e):
        return {tuple(sorted(map(tuple, pair))) for pair in e.tolist()}

    mirror_x, mirror_y = ij.copy(), ij.copy()
    mirror_x[..., 0] = grid - 1 - ij[..., 0]
    mirror_y[..., 1] = grid - 1 - ij[..., 1]
    if (grid - 1) % 2 == 0:  # an odd count leaves a middle row that no split mirrors
        assert edge_set(mirror_x) == edge_set(ij) == edge_set(mirror_y)
    corners = [0, grid - 1, grid * (grid - 1), grid * grid - 1]
    assert [int((edges == c).any(axis=1).sum()) for c in corners] == [3, 3, 3, 3]


def test_scene_digest_names_the_scene_not_the_episode():
    def digest(seed, **params):
        w = twin.make_world("fold", params=FoldParams(**params), render=None, seed=seed)
        try:
            return w.scene_digest()
        finally:
            w.close()

    assert digest(0) == digest(5)  # a seed moves the cloth; the scene stays
    assert len({digest(0), digest(0, grid=8), digest(0, mass=0.06)}) == 3


def test_params_variants_and_bad_params():
    p = FoldParams(size=0.16, aspect=1.25, grid=7, rgba=(0.8, 0.1, 0.1, 1.0), bending=2e4)
    w = twin.make_world("fold", params=p, render=None, seed=1)
    v = w.ground_truth()["cloth/flat_vertices"].reshape(7, 7, 3)
    assert np.linalg.norm(v[-1, 0] - v[0, 0]) == pytest.approx(0.16)
    assert np.linalg.norm(v[0, -1] - v[0, 0]) == pytest.approx(0.20)
    for _ in range(5):
        w.advance(0.02)
    assert np.isfinite(w.ground_truth()["cloth/vertices"]).all()
    for bad, match in (
        (dict(size=1.0), "size"),
        (dict(grid=3), "grid"),
        (dict(friction=-1.0), "friction"),
        (dict(rgba=(1, 0, 0)), "rgba"),
    ):
        with pytest.raises(ValueError, match=match):
            FoldParams(**bad)


def test_expert_grasps_and_lifts_the_edge(fold_world):
    """The expert's first phase: approach, pinch the near edge, lift -> grasp_lift."""
    w = fold_world
    w.reset(3)
    expert = w.expert()
    expert.reset()
    chunk = expert.infer({}, horizon=17, dt=0.02)["actions"]
    assert chunk.shape == (17, 14) and chunk.dtype == np.float32
    m = expert.motion
    t_lift = m.approach_s + m.descend_s + m.settle_s + m.close_s + m.hold_s + 0.35 * m.carry_s
    while w.time < t_lift:
        chunk = expert.infer({}, horizon=5, dt=0.02)["actions"]
        for q in chunk[:5]:
            w.set_targets(q)
            w.advance(0.02)
    assert w.score().subgoals["grasp_lift"], w.ground_truth()["cloth/vertices"][::9, 2]
    assert w.task.held(w.data)


def test_expert_plan_is_time_indexed_within_limits_and_follows_resets(fold_world):
    w = fold_world
    w.reset(5)
    expert = w.expert()
    expert.reset()
    first = expert.infer({}, horizon=17, dt=0.02)["actions"]
    q = expert._plan_q
    speed = np.abs(np.diff(q, axis=0)).max(axis=0) / expert.sample_dt
    arm = [i for i in range(14) if i not in (6, 13)]
    assert speed[arm].max() <= expert.motion.max_joint_speed * 1.05
    lo, hi = w.joints.joint_lo, w.joints.joint_hi
    assert np.all(q[:, arm] >= lo[arm] - 1e-6) and np.all(q[:, arm] <= hi[arm] + 1e-6)
    grip = q[:, [6, 13]]
    assert np.isfinite(q).all()
    assert np.all((grip >= twin.GRIPPER_CLOSED - 1e-9) & (grip <= twin.GRIPPER_OPEN + 1e-9))
    # A function of time: the chunk for t equals the plan sampled at t, step for step.
    assert np.allclose(first, expert.at(w.time + 0.02 * np.arange(17)), atol=1e-6)
    assert np.allclose(first[0], w.qpos14(), atol=1e-6)  # starts where the arms are
    w.reset(6)  # a new episode: the expert notices the new cloth pose and plans again
    again = expert.infer({}, horizon=17)["actions"]
    assert not np.array_equal(expert._plan_q, q) and again.shape == (17, 14)
