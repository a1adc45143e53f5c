"""The Foxglove layout shipped with iauv (``tools/layouts/iauv.json``), built with foxglove-sdk's layout
types (:mod:`foxglove.layouts`).

In Foxglove: open the log (or the live connection), then Layouts, "Import from file...", and pick
``iauv.json`` (its path: ``python -m iauv.tools.foxglove_layout --path``). It shows:

- a 3D view on the panel: the scene (panel, funnels, valve, connector, probes, vehicle), the frames, the
  estimated and true poses, displayed in ``view`` (the NED world turned z-up) and following the panel;
- the front camera and the left stereo camera with the detections drawn on them;
- plots of the homing error (estimate and truth, in the panel frame) and of the thrusters' thrust (from
  the truth, once a second: the hardware interface gives no setpoint reading);
- the phase and the docking nodes as state transitions (``/iauv/tree_state``);
- the log (phases, failures with reasons, events, faults, the end).

``python -m iauv.tools.foxglove_layout`` writes the file again from :func:`build_layout`; a test checks
that the shipped file is what it builds.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from foxglove import layouts as fl

from iauv.tools.foxglove_channels import (
    PANEL_TRUTH,
    TOPIC_HOMING_ERROR,
    TOPIC_LOG,
    TOPIC_POSE_ESTIMATE,
    TOPIC_POSE_TRUTH,
    TOPIC_SCENE,
    TOPIC_TREE_STATE,
    VIEW,
)

LAYOUT_PATH = Path(__file__).resolve().parent / "layouts" / "iauv.json"
THRUSTERS = ("surge_port", "surge_starboard", "heave_bow", "heave_stern", "sway")  # girona500.yaml order


def _image(camera: str) -> fl.ImagePanel:
    return fl.ImagePanel(
        title=f"{camera} camera",
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic=f"/camera/{camera}/image",
                calibration_topic=f"/camera/{camera}/calibration",
                annotations={f"/camera/{camera}/annotations": fl.ImageAnnotationSettings(visible=True)},
            )
        ),
    )


def build_layout() -> fl.Layout:
    three_d = fl.ThreeDeePanel(
        title="docking",
        config=fl.ThreeDeeConfig(
            fixed_frame=VIEW,
            follow_tf=PANEL_TRUTH,
            camera_state=fl.ThreeDeeCameraState(
                distance=6.0, perspective=True, phi=60.0, theta_offset=135.0
            ),
            topics={
                TOPIC_SCENE: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                TOPIC_POSE_ESTIMATE: fl.BaseRendererPoseTopicSettings(visible=True),
                TOPIC_POSE_TRUTH: fl.BaseRendererPoseTopicSettings(visible=True),
            },
        ),
    )
    homing = fl.PlotPanel(
        title="homing error (panel frame, m)",
        config=fl.PlotConfig(
            paths=[
                *[
                    fl.PlotSeries(value=f"{TOPIC_HOMING_ERROR}.estimate.{axis}_m", label=f"{axis} estimate")
                    for axis in "xyz"
                ],
                *[
                    fl.PlotSeries(
                        value=f"{TOPIC_HOMING_ERROR}.truth.{axis}_m",
                        label=f"{axis} truth",
                        line_style="dashed",
                    )
                    for axis in "xyz"
                ],
            ],
            show_legend=True,
        ),
    )
    thrust = fl.PlotPanel(
        title="thrust (N, truth, 1 Hz)",
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(value=f"/iauv/truth.truth.thrust_n[{i}]", label=name)
                for i, name in enumerate(THRUSTERS)
            ],
            show_legend=True,
        ),
    )
    phases = fl.StateTransitionsPanel(
        title="phases and docking nodes",
        config=fl.StateTransitionsConfig(
            paths=[
                fl.StateTransitionsSeries(value=f"{TOPIC_TREE_STATE}.phase", label="phase"),
                *[
                    fl.StateTransitionsSeries(value=f"{TOPIC_TREE_STATE}.nodes.{key}", label=key)
                    for key in ("guard", "home", "push")
                ],
            ]
        ),
    )
    log = fl.LogPanel(title="log", config=fl.LogConfig(topic_to_render=TOPIC_LOG, show_name=True))
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=0.45, content=three_d),
                fl.SplitItem(
                    proportion=0.25,
                    content=fl.SplitContainer(
                        direction="column",
                        items=[
                            fl.SplitItem(proportion=0.5, content=_image("front")),
                            fl.SplitItem(proportion=0.5, content=_image("stereo_left")),
                        ],
                    ),
                ),
                fl.SplitItem(
                    proportion=0.30,
                    content=fl.SplitContainer(
                        direction="column",
                        items=[
                            fl.SplitItem(proportion=0.3, content=homing),
                            fl.SplitItem(proportion=0.2, content=thrust),
                            fl.SplitItem(proportion=0.25, content=phases),
                            fl.SplitItem(proportion=0.25, content=log),
                        ],
                    ),
                ),
            ],
        )
    )


def layout_text() -> str:
    return json.dumps(json.loads(build_layout().to_json()), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m iauv.tools.foxglove_layout",
        description="Write (or locate) the Foxglove layout shipped with iauv.",
    )
    parser.add_argument("--path", action="store_true", help="print the shipped layout's path and exit")
    args = parser.parse_args(argv)
    if args.path:
        print(LAYOUT_PATH)
        return 0
    LAYOUT_PATH.parent.mkdir(exist_ok=True)
    LAYOUT_PATH.write_text(layout_text(), encoding="utf-8")
    print(LAYOUT_PATH, file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
