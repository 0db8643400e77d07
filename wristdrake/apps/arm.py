"""``wristdrake arm``: what the library made of a model (:mod:`wristdrake.station.arm_report`).

Takes a model (a file path or a ``package://`` URL) or a scenario, loads it as every
run does, prints the report, and optionally writes its JSON (``--json``) and a
starter scenario that crosses the wrist singularity (``--scenario-out``).
"""

import json
from pathlib import Path

from wristdrake import outputs
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.scenarios.package_paths import add_package_path_argument, with_package_paths
from wristdrake.station import arm_report


def add_arguments(parser):
    """Arguments of ``wristdrake arm``."""
    parser.add_argument(
        "model",
        nargs="?",
        default=None,
        help="model file (URDF, xacro or SDFormat) or package:// URL (or give --scenario)",
    )
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="FILE",
        help="take the model, arm block and limits from this scenario (file or shipped name)",
    )
    parser.add_argument(
        "--hand-frame",
        default=None,
        metavar="NAME",
        help="with MODEL: the hand frame (default: joint 6's child)",
    )
    parser.add_argument(
        "--base-frame",
        default=None,
        metavar="NAME",
        help="with MODEL: the base frame (default: joint 1's parent)",
    )
    parser.add_argument("--json", default=None, metavar="FILE", help="write the report as JSON")
    parser.add_argument(
        "--scenario-out",
        default=None,
        metavar="FILE",
        help="write a starter scenario that crosses the wrist singularity",
    )
    add_package_path_argument(parser)


def scenario_of(args):
    """The :class:`~wristdrake.scenarios.scenario.Scenario` whose arm the command reports."""
    if (args.model is None) == (args.scenario is None):
        raise ValueError("give a MODEL or --scenario FILE (one of the two)")
    if args.scenario is not None:
        if args.hand_frame is not None or args.base_frame is not None:
            raise ValueError(
                "--hand-frame and --base-frame go with MODEL; a scenario names its "
                "frames in arm.hand_frame and arm.base_frame"
            )
        return scen.load_scenario(examples_index.resolve_scenario(args.scenario))
    model = str(args.model)
    if not model.strip():
        raise ValueError("MODEL is empty; give a model file or a package:// URL")
    data = {"model": scen.model_from(Path.cwd(), model)}
    frames = (("hand_frame", args.hand_frame), ("base_frame", args.base_frame))
    arm_block = {k: v for k, v in frames if v is not None}
    if arm_block:
        data["arm"] = arm_block
    return scen.load_scenario(data=data)


def run(args):
    """``wristdrake arm``: print the report; write --json and --scenario-out."""
    json_path = scenario_path = None
    if args.json is not None:
        json_path = outputs.check_output_file(args.json, option="--json", remove=False)
    if args.scenario_out is not None:
        scenario_path = outputs.check_output_file(
            args.scenario_out, option="--scenario-out", remove=False
        )
        if json_path is not None and json_path.resolve() == scenario_path.resolve():
            raise ValueError("--json and --scenario-out name the same file")
    scenario = with_package_paths(scenario_of(args), args.package_path)
    report = arm_report.report_scenario(scenario)
    print(arm_report.format_text(report, model=scenario.model))
    if json_path is not None:
        text = json.dumps({"model": scenario.model, **report.to_dict()}, indent=2) + "\n"
        outputs.write_text(json_path, text)
        print(f"wrote {json_path}")
    if scenario_path is not None:
        outputs.write_text(
            scenario_path,
            arm_report.starter_scenario(report, scenario, folder=scenario_path.parent),
        )
        print(f"wrote {scenario_path}; run it with: wristdrake simulate {scenario_path} --out DIR")
    return 0
