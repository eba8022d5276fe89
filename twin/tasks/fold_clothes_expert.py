"""The scripted Clothes-Folding expert: each arm folds its own side's sleeve in (the left
first, the right a little later, so the two grippers never meet in the middle), then both
fold the hem onto the shoulders, then both carry the crease onto the shoulders (the packet
in half again).

Each of the three folds is the fold expert's move (`pinch_motion`): pinch an edge with the
gripper pointing down, its closing axis across the edge, fingers wide open, pinch point
just above the table; close; carry along an arc about the fold line; lay it a little short
of its target; open; rise; rest while the garment settles (and the scorer latches the
subgoal). Grasps are by friction only. The crease is first lifted a few millimetres and held
there, so the finger pinned on the packet closes on it before the carry; once the right
sleeve is let go, that gripper sweeps on a little, pushing its standing tip down forward.

Planning: each fold is planned with mink (`PinchPlanner`) from the garment's ground truth
when the expert's horizon first reaches it, starting from where the previous plan ends, so
the later folds grasp where the earlier ones really left the cloth. Within a fold the
expert is a function of time, as the fold expert: an executor that blends and lags a
little still gets consistent targets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import scene
from ..motion import JointTrajectory
from .fold_clothes_scorer import SUBGOALS, ClothesScorer
from .garment import GarmentMesh
from .pinch_motion import ArmPath, PinchPlanner, down_rot

if TYPE_CHECKING:
    from .base import WorldView

# Each phase is planned from ground truth when the horizon reaches it; the redo, settle and
# re-lay phases only run where the garment needs it, and take no time otherwise. The re-lay
# runs twice: a crease end whose re-lay slipped gets a second one. Each waits for the
# garment to settle first: a crease still springing back is not where it will lie.
PHASES = ("sleeves", "left_sleeve_redo", "right_sleeve_redo", "first_fold", "second_fold",
          "settle", "re_lay", "settle", "re_lay")
Z0 = scene.TABLE_CENTER[2] + scene.TABLE_HALF[2]
SLEEVES = ("left_sleeve", "right_sleeve")  # each arm's own sleeve's subgoal


@dataclass(frozen=True)
class ClothesMotion:
    """The expert's timing (s) and geometry (m), per fold."""

    approach_s: float = 1.6  # to above the next grasp point (turning the gripper)
    descend_s: float = 0.7
    settle_s: float = 0.2
    close_s: float = 0.6
    hold_s: float = 0.4  # the fingers close slowly on cloth: lift once they pinch
    sleeve_carry_s: float = 2.0
    # The right arm starts its sleeve this much later: both grippers, closing across the
    # sleeves (along x), would meet near the middle (their gripper bars collide). At 2.2 s
    # the right one's carry reached the middle while the left was still rising there: the
    # executor's arm-arm margin held it 5-7 cm behind its plan mid-carry (stack, seed
    # 60000); from 3.0 s on its carry's second half starts once the left has backed out.
    sleeve_stagger_s: float = 3.0
    fold_carry_s: float = 3.0
    lay_s: float = 0.2
    open_s: float = 0.4
    retreat_s: float = 0.6
    rest_s: float = 0.6  # still after each fold: the garment settles, the subgoal latches
    hover: float = 0.07
    pinch_height: float = 0.010
    crease_pinch_height: float = 0.009  # finger tips 1 mm above the table
    release_height: float = 0.02
    crease_release_height: float = 0.04  # above the packet's two layers and the sleeves
    sleeve_release_offset: float = 0.0  # along the fold, from the sleeve's mirror image
    # The sleeve's tip stands up between the fingers when laid (its vertices 1-2 cm above
    # the pinch point); let go, it fell forward (the tip 1.2-1.9 cm past its target) or,
    # in 4 of 28 sleeves, back onto the sleeve (2.7-3 cm short, raised: the tolerance is
    # 3; stack, seeds 60100-60113). Open, the right arm sweeps on along the fold, 5 mm up
    # (its trailing finger pushes the tip down ahead), before it rises: with 2 cm on both
    # arms none of the 28 fell back (sleeves only), at 1.2 cm 60105's right one did. The
    # left arm does not sweep: its gripper bar (closing along x, 7 cm to each side of the
    # pinch point) swept into the right one's, waiting over its sleeve (the executor's
    # arm-arm limit bound at 2 mm), and at 1.2 cm a left tip still fell back (60200).
    sleeve_sweep: float = 0.02  # the right arm's
    sweep_lift: float = 0.005
    sweep_s: float = 0.3
    release_offset: float = -0.02  # along the fold, from the far edge
    # The thick packet's crease wraps short of its grasp; carried further (5 cm), it drags
    # the packet's top layer out past the shoulders (run_expert, seeds 60000-60007).
    crease_release_offset: float = 0.04
    # Closing on the crease, the inner finger lands on the packet and stays pinned there (it
    # presses the packet into the table; the pinch point sat 1 cm inward of its plan) while
    # the outer one alone pushes the crease in against it (pads 2 cm or more apart).
    # Carried at once, the inner finger only swung shut once it came off the packet, and
    # the crease had often slipped out by then (the inner finger read fully closed;
    # 5 of 14 stack episodes, seeds 60100-60113). Lifted 6 mm slowly first and held there,
    # the freed inner finger closes on the crease before the carry and stays on cloth (it
    # read 0.18-0.21 of its opening through the carry, not 0.04): seeds 60108 and 60109
    # (a crease end had slipped in each) went from 75 to 100.
    crease_unstick: float = 0.006
    unstick_s: float = 0.4
    unstick_wait_s: float = 0.3
    arc_slack: float = 0.01
    retreat_height: float = 0.06
    # After a sleeve, back out toward the arm's own side this far: at 10 cm the left arm's
    # gripper bar stayed 0-2 cm from the right one's while that laid its sleeve and rose
    # (the plan's arm-arm distance; the executor keeps 3 cm and pushed the right arm off);
    # 16 cm kept the plan's 5 cm until the right arm swept 2 cm further in (4.0 cm).
    sleeve_retreat_out: float = 0.18
    sleeve_backout_s: float = 0.5  # at once: the executor keeps the arms 3 cm apart, and the
    # left one, lingering near the middle, pushed the right off its sleeve
    max_joint_speed: float = 1.5  # rad/s, arm joints, in the plan
    # Re-lay (closed loop, from ground truth once the second fold has settled): if the
    # scorer's second-fold measure misses, each arm whose half of the moved rows (the
    # crease and its neighbours) lies more than `re_lay_gap` (mean) off its targets (a
    # crease end whose grasp slipped in the carry fell back 4-10 cm) pinches the crease
    # where it lies and drags that half by its mean offset; otherwise both arms stay still.
    # Aimed at the crease alone, the row next to it rode 4-5 cm past (it does in every
    # fold) and the mean missed (60424: crease 2.5 cm over, that row 6.9, mean 4.4 cm).
    re_lay_gap: float = 0.01  # a half's mean: its crease lies about half as far again off
    # Planned while the crease still sprang back (10-24 cm/s), a re-lay closed on air where
    # it had been (seed 60403: it moved 3 cm and fell 3 cm more). While the garment moves
    # (faster than the rubric's rest speed), the arms wait this long before the re-lay.
    settle_wait_s: float = 1.5
    re_lay_lift: float = 0.015  # up from the crease, to drag it over the packet
    # Past the target along the fold, where the half lies short (its mean: the crease goes
    # further): a crease re-laid onto its target crept back 0.4-0.6 cm over the next 25 s
    # (60403, 60418). Aimed at the crease alone, 2.5 cm past held (60424), and 3.5 cm had
    # been needed while the re-lay was planned on a crease still springing back.
    re_lay_offset: float = 0.01
    # A re-lay runs unless the crease edge is within this share of the scorer's tolerance
    # (and the rest of the measure within it): one that just passed as it settled crept
    # back out (60403, 60418 above). The mean of a good fold reads 1.8-2.9 cm (the row
    # next to the crease rides past), so it keeps the whole tolerance: with the margin on
    # it too, most episodes ran a re-lay (median 37.7 s of sim time, not 29).
    re_lay_margin: float = 0.8
    re_lay_pinch: float = 0.003  # pinch point above the sleeve tip's vertices (tips under them)
    # A crease left short often lies bunched up, 2-3 cm above its own bottom layer (60403,
    # 60418): pinched 3 mm above its vertex, the fingers closed on air over that layer. The
    # pinch point goes this far above the lowest layer next to the crease instead (the
    # finger tips 1 mm above that layer's underside, as the second fold's over the table).
    crease_layer_pinch: float = 0.005
    re_lay_lift_s: float = 0.4
    drag_s: float = 1.5
    # Sleeve redo (closed loop, from ground truth once the sleeves have settled): a sleeve
    # whose tip edge lies more than `sleeve_redo_gap` (mean) from its mirror image about the
    # seam is pinched at the middle of its tip edge where it lies and dragged there (still
    # over the body), or folded again (fallen back past the seam). One arm at a time: the
    # two folded tips lie 5 cm apart, closer than the executor lets the grippers come.
    sleeve_redo_gap: float = 0.025

    def duration(self, phase: str) -> float:
        sweep = self.sweep_s if self.sleeve_sweep > 0 else 0.0  # the sleeves' sweep
        if phase.endswith("_redo"):
            return (self.approach_s + self.descend_s + self.settle_s + self.close_s
                    + self.hold_s + max(2 * self.re_lay_lift_s + self.drag_s,
                                        self.sleeve_carry_s + sweep)
                    + self.lay_s + self.open_s + self.retreat_s + self.sleeve_backout_s
                    + self.rest_s)
        if phase == "settle":
            return self.settle_wait_s
        if phase == "re_lay":
            return (self.approach_s + self.descend_s + self.settle_s + self.close_s
                    + self.hold_s + 2 * self.re_lay_lift_s + self.drag_s + self.lay_s
                    + self.open_s + self.retreat_s
                    + self.rest_s)
        carry = self.sleeve_carry_s if phase == "sleeves" else self.fold_carry_s
        sleeves = phase == "sleeves"
        hold = self.hold_s
        if phase == "second_fold" and self.crease_unstick > 0:
            hold += self.unstick_s + self.unstick_wait_s
        return (
            (self.sleeve_stagger_s + self.sleeve_backout_s + sweep if sleeves else 0.0)
            + self.approach_s + self.descend_s + self.settle_s + self.close_s + hold
            + carry + self.lay_s + self.open_s + self.retreat_s + self.rest_s
        )

    @property
    def total(self) -> float:
        return sum(self.duration(p) for p in PHASES)


class ClothesExpert:
    """The scripted expert bound to a fold_clothes world (see the module docstring)."""

    def __init__(
        self,
        world: WorldView,
        mesh: GarmentMesh,
        scorer: ClothesScorer,
        motion: ClothesMotion | None = None,
        sample_dt: float = 0.02,
    ):
        self.world = world
        self.mesh = mesh
        self.scorer = scorer  # the task's: the re-lay aims at the rubric's own targets
        self.motion = motion or ClothesMotion()
        self.planner = PinchPlanner(
            world.joints.joint_lo, world.joints.joint_hi, self.motion.max_joint_speed, sample_dt
        )
        self.sample_dt = sample_dt
        self._plans: list[JointTrajectory] = []
        self._episode = -1

    # --- the policy face -------------------------------------------------------------------
    def reset(self) -> None:
        self._plans = []

    def infer(self, obs: dict, horizon: int = 17, dt: float = 0.02) -> dict[str, np.ndarray]:
        now = self.world.time
        if not self._plans or self.world.episode != self._episode or now < self._plans[0].t0:
            self._episode = self.world.episode  # a new episode
            self._plans = []
            self._plan(now, self.world.qpos14())
        t = now + dt * np.arange(horizon)
        while len(self._plans) < len(PHASES) and t[-1] >= self._plans[-1].end_time:
            last = self._plans[-1]
            self._plan(last.end_time, last.q[-1])
        return {"actions": self.at(t).astype(np.float32)}

    def at(self, t: np.ndarray | float) -> np.ndarray:
        """The planned 14-vector targets at sim time(s) t (held at both ends)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = self._plans[0].at(t)
        for plan in self._plans[1:]:
            later = t >= plan.t0
            out[later] = plan.at(t[later])
        return out

    @property
    def end_time(self) -> float:
        """Sim time at which the last fold's plan is complete."""
        current = bool(self._plans) and self.world.episode == self._episode
        return (self._plans[0].t0 if current else self.world.time) + self.motion.total

    # --- planning --------------------------------------------------------------------------
    def _plan(self, t0: float, q14: np.ndarray) -> None:
        phase = PHASES[len(self._plans)]
        verts = self.world.ground_truth()["cloth/vertices"]
        starts = self.planner.pinch_poses(q14)
        paths = getattr(self, f"_{phase}")(verts, starts)
        if paths is None:  # nothing to do: hold still for one sample, on to the next phase
            q = np.repeat(np.asarray(q14, dtype=np.float64)[None], 2, axis=0)
        else:
            q = self.planner.follow(q14, paths, self.motion.duration(phase))
        self._plans.append(JointTrajectory(t0, self.sample_dt, q))

    def _vertex(self, verts: np.ndarray, c: float, r: float) -> np.ndarray:
        """The garment at grid column c, row r (halves: the mean of the two neighbours)."""
        cs = sorted({int(np.floor(c)), int(np.ceil(c))})
        rs = sorted({int(np.floor(r)), int(np.ceil(r))})
        return np.mean([verts[self.mesh.index(a, b)] for a in cs for b in rs], axis=0)

    def _fold_path(self, start, grasp, fold, depth, release_offset, carry_s, sign, pinch,
                   release_height, wait_s=0.0, rest_s=0.0, retreat_out=0.0, backout_s=0.0,
                   sweep=0.0, unstick=0.0):
        """One arm's path for one fold: grasp at `grasp` (xy), carry over the fold line at
        depth / 2 along `fold`, lay `release_offset` short of depth, let go, rise (and back
        `retreat_out` against the fold), rest; `wait_s` above the grasp point first, and
        `rest_s` more at the end; `backout_s` for backing out."""
        m = self.motion
        rot = down_rot(sign * fold[:2])
        g = np.array([grasp[0], grasp[1], Z0 + pinch])
        centre = g + fold * depth / 2
        release = g + fold * (depth + release_offset)
        release[2] = Z0 + release_height
        hover = g + [0.0, 0.0, m.hover - pinch]
        up = release + [0.0, 0.0, m.retreat_height]
        path = ArmPath(start[0], start[1], scene.GRIPPER_OPEN)
        path.to(m.approach_s, hover, scene.GRIPPER_OPEN, rot=rot)
        if wait_s > 0:
            path.to(wait_s)
        (
            path.to(m.descend_s, g)
            .to(m.settle_s)
            .to(m.close_s, grip=scene.GRIPPER_CLOSED)
            .to(m.hold_s)
        )
        if unstick > 0:  # a slow short lift, then still: the fingers close on what they hold
            path.to(m.unstick_s, g + [0.0, 0.0, unstick]).to(m.unstick_wait_s)
        (
            path.to(carry_s, release, arc=(centre, fold, m.arc_slack))
            .to(m.lay_s)
            .to(m.open_s, grip=scene.GRIPPER_OPEN)
        )
        if sweep > 0:  # open, push the edge standing up between the fingers down ahead
            path.to(m.sweep_s, release + fold * sweep + [0.0, 0.0, m.sweep_lift])
            up = path.p + [0.0, 0.0, m.retreat_height - m.sweep_lift]
        path.to(m.retreat_s, up)
        if backout_s > 0:  # only once clear: fingers that still touch drag the edge back
            path.to(backout_s, up - fold * retreat_out)
        return path.to(m.rest_s + rest_s)

    def _sleeves(self, verts, starts) -> list[ArmPath]:
        s = self.mesh.shape
        r = s.body_rows - (s.sleeve_rows / 2)  # the middle of the sleeve's tip edge
        paths = []
        # The left arm folds the left sleeve (tip column 0), the right arm the right one;
        # closing axes as the fold expert's: along the fold (left), against it (right).
        m = self.motion
        for start, tip_c, seam_c, sign, wait_s, sweep in (
            (starts[0], 0, s.sleeve_cols, 1.0, 0.0, 0.0),
            (starts[1], s.cols, s.cols - s.sleeve_cols, 1.0, m.sleeve_stagger_s, m.sleeve_sweep),
        ):
            tip, seam = self._vertex(verts, tip_c, r), self._vertex(verts, seam_c, r)
            fold = _horizontal(seam - tip)
            length = float(np.dot(seam[:2] - tip[:2], fold[:2]))
            paths.append(self._fold_path(start, tip, fold, 2 * length, m.sleeve_release_offset,
                                         m.sleeve_carry_s, sign, m.pinch_height,
                                         m.release_height, wait_s=wait_s,
                                         rest_s=m.sleeve_stagger_s - wait_s,
                                         retreat_out=m.sleeve_retreat_out,
                                         backout_s=m.sleeve_backout_s, sweep=sweep))
        return paths

    def _first_fold(self, verts, starts) -> list[ArmPath]:
        s = self.mesh.shape
        cols = (s.sleeve_cols + 1, s.sleeve_cols + s.body_cols - 1)  # second in from a corner
        m = self.motion
        return self._garment_fold(verts, starts, cols, 0, s.body_rows, m.pinch_height,
                                  m.release_offset, m.release_height)

    def _second_fold(self, verts, starts) -> list[ArmPath]:
        s = self.mesh.shape
        cols = (s.sleeve_cols + 1, s.sleeve_cols + s.body_cols - 1)
        m = self.motion
        return self._garment_fold(verts, starts, cols, s.body_rows // 2, s.body_rows,
                                  m.crease_pinch_height, m.crease_release_offset,
                                  m.crease_release_height, unstick=m.crease_unstick)

    def _left_sleeve_redo(self, verts, starts) -> list[ArmPath] | None:
        return self._sleeve_redo(verts, starts, 0)

    def _right_sleeve_redo(self, verts, starts) -> list[ArmPath] | None:
        return self._sleeve_redo(verts, starts, 1)

    def _sleeve_cols(self, arm: int) -> tuple[int, int]:
        s = self.mesh.shape
        return (0, s.sleeve_cols) if arm == 0 else (s.cols, s.cols - s.sleeve_cols)

    def sleeve_off(self, verts: np.ndarray, arm: int) -> tuple[float, np.ndarray]:
        """How far the arm's sleeve tip edge lies from its mirror image about the seam (the
        mean over the edge, m) and the mean xy move that puts it there."""
        s = self.mesh.shape
        flat = self.world.ground_truth()["cloth/flat_vertices"]
        tip_c, seam_c = self._sleeve_cols(arm)
        rows = np.arange(s.body_rows - s.sleeve_rows, s.body_rows + 1)
        tips = self.mesh.indices(np.full(len(rows), tip_c), rows)
        seams = self.mesh.indices(np.full(len(rows), seam_c), rows)
        target = 2 * flat[seams, :2] - flat[tips, :2]  # the row is normal to the seam
        off = float(np.linalg.norm(verts[tips, :2] - target, axis=1).mean())
        return off, target.mean(axis=0) - verts[tips, :2].mean(axis=0)

    def _sleeve_redo(self, verts, starts, arm: int) -> list[ArmPath] | None:
        """The arm's sleeve again, if its tip edge lies off its mirror image about the seam
        (the rubric's target, from the flat layout); the other arm stays still."""
        s, m = self.mesh.shape, self.motion
        truth = self.world.ground_truth()
        flat = truth["cloth/flat_vertices"]
        tip_c, seam_c = self._sleeve_cols(arm)
        off, offset = self.sleeve_off(verts, arm)
        # A latched sleeve stays scored whatever happens to it: the tip edge measured while
        # it still settles read 2.9 cm on one that had latched at 1.9 (seed 10000).
        latched = bool(truth["task/subgoals"][SUBGOALS.index(SLEEVES[arm])])
        if latched or off <= m.sleeve_redo_gap:
            return None
        r = s.body_rows - (s.sleeve_rows / 2)
        tip = self._vertex(verts, tip_c, r)
        flat_seam = self._vertex(flat, seam_c, r)
        fold = _horizontal(flat_seam - self._vertex(flat, tip_c, r))
        still = ArmPath(starts[1 - arm][0], starts[1 - arm][1], scene.GRIPPER_OPEN)
        still.to(m.duration("left_sleeve_redo"))
        if np.dot(tip[:2] - flat_seam[:2], fold[:2]) < 0:  # fallen back: fold it again
            length = float(np.dot(flat_seam[:2] - tip[:2], fold[:2]))
            path = self._fold_path(starts[arm], tip, fold, 2 * length, m.sleeve_release_offset,
                                   m.sleeve_carry_s, 1.0, m.pinch_height, m.release_height,
                                   retreat_out=m.sleeve_retreat_out, backout_s=m.sleeve_backout_s,
                                   sweep=m.sleeve_sweep if arm == 1 else 0.0)
        else:  # over the body, off its place: drag it there, as the re-lay drags a crease
            g = tip + [0.0, 0.0, m.re_lay_pinch]
            path = self._drag_path(starts[arm], g, np.array([*offset, 0.0]), down_rot(fold[:2]))
            up = path.p
            path.to(m.sleeve_backout_s, up - fold * m.sleeve_retreat_out).to(m.rest_s)
        paths = [path, still]
        return paths if arm == 0 else paths[::-1]

    def _drag_path(self, start, g, move, rot) -> ArmPath:
        """Pinch at `g`, lift a little, drag by `move` (xy), press down, let go, rise."""
        m = self.motion
        lifted = g + [0.0, 0.0, m.re_lay_lift]
        laid = g + move  # pressed down: let go from the lift's height, a crease fell back
        up = laid + [0.0, 0.0, m.retreat_height]  # 2 cm (seed 60000)
        path = ArmPath(start[0], start[1], scene.GRIPPER_OPEN)
        return (
            path.to(m.approach_s, g + [0.0, 0.0, m.hover], scene.GRIPPER_OPEN, rot=rot)
            .to(m.descend_s, g)
            .to(m.settle_s)
            .to(m.close_s, grip=scene.GRIPPER_CLOSED)
            .to(m.hold_s)
            .to(m.re_lay_lift_s, lifted)
            .to(m.drag_s, lifted + move)
            .to(m.re_lay_lift_s, laid)
            .to(m.lay_s)
            .to(m.open_s, grip=scene.GRIPPER_OPEN)
            .to(m.retreat_s, up)
        )

    def _settle(self, verts, starts) -> list[ArmPath] | None:
        """Both arms still while the garment moves; nothing once it is at rest."""
        speed = np.linalg.norm(self.world.ground_truth()["cloth/velocities"], axis=1)
        if speed.max(initial=0.0) <= self.scorer.rubric.rest_speed:
            return None
        return [ArmPath(p, r, scene.GRIPPER_OPEN).to(self.motion.settle_wait_s)
                for p, r in starts]

    def _re_lay(self, verts, starts) -> list[ArmPath] | None:
        """If the second fold misses the scorer's measure, each arm whose half of the moved
        rows lies off its targets drags it there (a pinch where the crease lies, a short
        lift, a straight drag, lay, open); where short, a little past, against its creep."""
        s, m = self.mesh.shape, self.motion
        if self._second_fold_holds(verts):
            return None  # the fold holds as it lies: a drag could only spoil it
        moved, target = self.scorer.targets("second_fold")
        fold = self._second_fold_axis()
        cols = (s.sleeve_cols + 1, s.sleeve_cols + s.body_cols - 1)
        halves = (self.mesh.col[moved] <= s.cols / 2, self.mesh.col[moved] >= s.cols / 2)
        paths, any_off = [], False
        for start, c, sign, half in zip(starts, cols, (1.0, -1.0), halves, strict=True):
            off = np.array([*(target[half] - verts[moved[half], :2]).mean(axis=0), 0.0])
            if np.linalg.norm(off) <= m.re_lay_gap:
                paths.append(ArmPath(start[0], start[1], scene.GRIPPER_OPEN)
                             .to(m.duration("re_lay")))
                continue
            any_off = True
            short = float(np.dot(off, fold)) > 0
            move = off + fold * (m.re_lay_offset if short else 0.0)
            g = self._crease_pinch(verts, c)
            paths.append(self._drag_path(start, g, move, down_rot(sign * fold[:2])).to(m.rest_s))
        return paths if any_off else None

    def _second_fold_holds(self, verts) -> bool:
        """The scorer's second-fold measure, within `re_lay_margin` of its tolerance."""
        got = self.scorer.measure("second_fold", verts)
        return got.within(self.scorer.rubric.layered_frac, edge_share=self.motion.re_lay_margin)

    def _crease_pinch(self, verts, c: int) -> np.ndarray:
        """The re-lay's pinch point on the crease at column c: at its vertex, just above
        the lowest of the layers next to it (and never below the second fold's own)."""
        s, m = self.mesh.shape, self.motion
        r = s.body_rows // 2
        cols, rows = np.meshgrid([c - 1, c, c + 1], [r - 1, r, r + 1])
        low = float(verts[self.mesh.indices(cols.ravel(), rows.ravel()), 2].min())
        g = self._vertex(verts, c, r).copy()
        g[2] = max(Z0 + m.crease_pinch_height, low + m.crease_layer_pinch)
        return g

    def _second_fold_axis(self) -> np.ndarray:
        """The garment's hem-to-shoulders direction as laid out (the rubric's frame)."""
        flat = self.world.ground_truth()["cloth/flat_vertices"]
        c = self.mesh.shape.cols // 2
        return _horizontal(flat[self.mesh.index(c, self.mesh.shape.body_rows)]
                           - flat[self.mesh.index(c, 0)])

    def _garment_fold(self, verts, starts, cols, near_row, far_row, pinch, offset,
                      release_height, **grasp) -> list[ArmPath]:
        """Both arms carry the edge at `near_row` onto the one at `far_row`."""
        paths = []
        for start, c, sign in zip(starts, cols, (1.0, -1.0), strict=True):
            near, far = self._vertex(verts, c, near_row), self._vertex(verts, c, far_row)
            fold = _horizontal(far - near)
            depth = float(np.dot(far[:2] - near[:2], fold[:2]))
            paths.append(self._fold_path(start, near, fold, depth, offset,
                                         self.motion.fold_carry_s, sign, pinch, release_height,
                                         **grasp))
        return paths


def _horizontal(v: np.ndarray) -> np.ndarray:
    out = np.array([v[0], v[1], 0.0])
    return out / np.linalg.norm(out)
