"""The default review layout, saved in every recording as its default blueprint.

Top: the cameras (RGB, then depth, per camera) whose frames the recording keeps, and
for the others what the policy saw of them. Middle: joints per joint with
the four pipeline stages overlaid (a tab per arm), the 3D scene, sensor health with
z_mod and state lanes. Bottom: routing heatmaps, chunk latency and modality share, the
safety event log, the episode's metadata; at the end, the experts x time heatmaps.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from robots.aloha.description import CAMERAS as DEFAULT_CAMERAS
from robots.aloha.description import JOINT_NAMES
from stack.recorder import entities as E


def default_joint_names() -> list[str]:
    return list(JOINT_NAMES)


def build(
    cameras: Sequence[str] = DEFAULT_CAMERAS,
    joint_names: Sequence[str] | None = None,
    kept: Sequence[str] | None = None,
) -> rrb.Blueprint:
    """`kept`: the cameras whose own frames are recorded (None: all)."""
    names = list(joint_names or default_joint_names())
    kept = list(cameras) if kept is None else [c for c in cameras if c in kept]
    return rrb.Blueprint(
        rrb.Vertical(
            _camera_row(cameras, kept), _state_row(names), _policy_row(cameras),
            row_shares=[3, 5, 3],
        ),
        rrb.TimePanel(timeline=E.SIM_TIME, state="collapsed", play_state="following"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )


def _state_row(names: list[str]) -> rrb.Horizontal:
    """Joints at every stage, the 3D robot with the twin's truth, sensor health."""
    return rrb.Horizontal(
        _joint_tabs(names),
        rrb.Spatial3DView(
            name="3D: robot, twin truth, chunk paths",
            origin=E.WORLD,
            contents=[f"{E.WORLD}/**", f"{E.TWIN}/**"],
        ),
        rrb.Vertical(
            rrb.TimeSeriesView(
                name="sensor health (score) and z_mod",
                origin=E.HEALTH,
                contents=[f"{E.HEALTH}/**"],
                axis_y=rrb.ScalarAxis(range=(-0.05, 1.05), zoom_lock=True),
            ),
            rrb.StateTimelineView(
                name="sensor states and subgoals",
                origin="/",
                contents=[f"{E.HEALTH}/**", f"{E.SUBGOALS}/**"],
            ),
        ),
        column_shares=[5, 3, 3],
    )


def _policy_row(cameras: Sequence[str]) -> rrb.Horizontal:
    """Chunks and routing, latencies (the policy's, and the loop's on the wall clock),
    safety events, the episode's config and summary, what the policy saw."""
    return rrb.Horizontal(
        rrb.Tabs(
            rrb.TensorView(name="routing: experts [layer x expert]", origin=E.ROUTING_EXPERTS),
            rrb.TensorView(name="routing: tokens [layer x token]", origin=E.ROUTING_TOKENS),
            rrb.TensorView(name="routing over time: experts x chunk, all layers",
                           origin=E.OVER_TIME_ALL,  # dims [expert, chunk]
                           slice_selection=rrb.TensorSliceSelection(width=1, height=0)),
            rrb.TensorView(name="routing over time: experts x chunk, per layer (slider)",
                           origin=E.OVER_TIME_LAYERS,  # dims [layer, expert, chunk]
                           slice_selection=rrb.TensorSliceSelection(width=2, height=1)),
            rrb.TensorView(name="chunk [step x joint]", origin=E.CHUNK, contents=[E.CHUNK]),
        ),
        rrb.Vertical(
            rrb.TimeSeriesView(name="chunk latency (ms)", origin=E.CHUNK_LATENCY),
            rrb.TimeSeriesView(
                name="tokens to modality experts (share)",
                origin=E.ROUTING_MODALITY_SHARE,
                axis_y=rrb.ScalarAxis(range=(-0.05, 1.05), zoom_lock=True),
            ),
            rrb.TimeSeriesView(name="control step lateness (ms, wall clock)",
                               origin=E.LOOP_LATENESS),
        ),
        rrb.TextLogView(name="safety events", origin=E.SAFETY_EVENTS),
        rrb.Tabs(
            rrb.TextDocumentView(name="episode", origin=E.META_CONFIG),
            rrb.TextDocumentView(name="summary", origin=E.META_SUMMARY),
            *[rrb.Spatial2DView(name=f"policy input {c}", origin=E.policy_input_rgb(c))
              for c in cameras],
        ),
        column_shares=[3, 3, 4, 3],
    )


def _camera_row(cameras: Sequence[str], kept: Sequence[str]) -> rrb.Horizontal:
    views = [rrb.Spatial2DView(name=f"{c} RGB", origin=E.cam_rgb(c)) if c in kept else
             rrb.Spatial2DView(name=f"{c} (policy input)", origin=E.policy_input_rgb(c))
             for c in cameras]
    views += [rrb.Spatial2DView(name=f"{c} depth", origin=E.cam_depth(c)) for c in kept]
    return rrb.Horizontal(*views)


def _joint_tabs(names: list[str]) -> rrb.Tabs:
    """One plot per joint with measured / policy / limited / command overlaid."""
    half = len(names) // 2
    arms = [("left arm", range(0, half)), ("right arm", range(half, len(names)))]
    return rrb.Tabs(
        *[
            rrb.Grid(*[_joint_view(names, j) for j in idx], name=arm, grid_columns=4)
            for arm, idx in arms
        ]
    )


def _joint_view(names: list[str], j: int) -> rrb.TimeSeriesView:
    # Rerun 0.41's web viewer hangs on a blueprint with per-view overrides, so the stages
    # of one joint come from their own entity (entities.joint) rather than from filtering
    # the four 14-series in the view.
    # The stage colours are the same in every plot: one legend per arm is enough.
    first = j in (0, len(names) // 2)
    return rrb.TimeSeriesView(
        name=names[j],
        origin=E.joint(names[j]),
        plot_legend=rrb.PlotLegend(corner="LeftTop", visible=first),
    )
