"""Write the Foxglove layout shipped in the docs, ``docs/foxglove/offboard-fxt.json``.

Built from the channel table the live view and ``flight.mcap`` publish
(:mod:`offboard_fxt.runtime.channels`), so its topics and fields are the ones a flight sends: a
3-D panel in the ``enu`` frame (vehicle pose, reference pose, the vehicle with its commanded
thrust arrow, the reference path) beside plots of the position error, the observer estimate,
the thrust and tilt commands, the link timing, and the phase and mode over time. Each panel's
configuration comes from the Foxglove SDK's layout classes (``foxglove.layouts``, which check
the fields); the file is in the form Foxglove's *Import from file* reads (``configById`` and a
``layout`` tree of splits). Needs the ``live`` extra.

    python scripts/foxglove_layout.py [--check]     # --check: fail if the shipped file differs
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
OUT = ROOT / "docs" / "foxglove" / "offboard-fxt.json"


def layout_json() -> str:
    """The layout as indented JSON."""
    import foxglove.layouts as fl

    from offboard_fxt.runtime import channels as ch

    def plot(title: str, topic: str, fields: list[str]) -> fl.PlotPanel:
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=f"{topic}.{f}", label=f, enabled=True) for f in fields],
            show_legend=True, x_axis_val="timestamp"))

    topics = {
        ch.POSE_TOPICS[0]: fl.BaseRendererPoseTopicSettings(visible=True, type="axis", axis_scale=0.4),
        ch.POSE_TOPICS[1]: fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", color="#2ca02c"),
        ch.SCENE_VEHICLE: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
        ch.SCENE_PATH: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
    }
    three = fl.ThreeDeePanel(title="vehicle, reference and thrust (ENU)", config=fl.ThreeDeeConfig(
        follow_tf=ch.FRAME_ID, topics=topics))
    phases = fl.StateTransitionsPanel(title="phase and mode", config=fl.StateTransitionsConfig(paths=[
        fl.StateTransitionsSeries(value="/flight/phase.phase", label="phase", enabled=True),
        fl.StateTransitionsSeries(value="/flight/phase.mode", label="mode", enabled=True)]))
    plots = [
        plot("position error [m]", "/tracking/error", ["ex_m", "ey_m", "ez_m", "norm_m"]),
        plot("observer estimate [m/s^2]", "/observer/estimate", ["dhat_x_m_s2", "dhat_y_m_s2", "dhat_z_m_s2"]),
        plot("thrust [N]", "/command/thrust", ["thrust_cmd_n", "thrust_sent_n"]),
        plot("tilt command [deg]", "/command/attitude", ["tilt_cmd_deg"]),
        plot("link [ms]", "/link/timing", ["rtt_ms", "state_age_ms", "compute_ms"]),
    ]
    app_type = {"ThreeDee": "3D", "Plot": "Plot", "StateTransitions": "StateTransitions"}
    config_by_id = {}

    def panel_id(panel, name: str) -> str:
        d = json.loads(panel.to_json())
        pid = f"{app_type[d['panelType']]}!{name}"
        config_by_id[pid] = {**d.get("config", {}), "foxglovePanelTitle": d["title"]}
        return pid

    def column(ids: list[str]):
        # equal heights from nested binary splits: the first takes 1/n of what is left
        if len(ids) == 1:
            return ids[0]
        return {"first": ids[0], "second": column(ids[1:]), "direction": "column",
                "splitPercentage": round(100.0 / len(ids), 3)}

    names = ["error", "observer", "thrust", "tilt", "link"]
    right = column([panel_id(p, n) for p, n in zip(plots, names, strict=True)] + [panel_id(phases, "phase")])
    tree = {"first": panel_id(three, "scene"), "second": right, "direction": "row", "splitPercentage": 60}
    layout = {"configById": config_by_id, "layout": tree, "globalVariables": {}, "userNodes": {},
              "playbackConfig": {"speed": 1}}
    return json.dumps(layout, indent=1) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the shipped file instead of writing")
    args = ap.parse_args(argv)
    text = layout_json()
    if args.check:
        if OUT.read_text() != text:
            print(f"{OUT.relative_to(ROOT)} differs from the channel table: run scripts/foxglove_layout.py")
            return 1
        return 0
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(OUT.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())
