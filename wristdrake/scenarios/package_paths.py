"""``--package-path DIR``: the option every command that takes a model has, and its effect."""

import dataclasses

from wristdrake.arms import model_files


def add_package_path_argument(parser):
    """``--package-path DIR`` (repeatable), for every command that takes a model."""
    parser.add_argument(
        "--package-path",
        action="append",
        default=[],
        metavar="DIR",
        help="a folder searched for packages (package.xml) that the model's package:// "
        "URLs and $(find) name, besides the scenario's packages: and ROS_PACKAGE_PATH; "
        "repeatable",
    )


def with_package_paths(scenario, paths):
    """``scenario`` with the ``--package-path`` folders ``paths`` added to its ``packages``.

    Raises:
        ValueError: a folder that does not exist (named with the option).
    """
    if not paths:
        return scenario
    folders = [str(model_files.check_folder(p, "--package-path")) for p in paths]
    return dataclasses.replace(scenario, packages=list(scenario.packages) + folders)
