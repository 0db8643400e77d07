"""What to run: scenario files, command schedules, the shipped scenarios and maneuvers."""

from wristdrake.scenarios.catalog import (  # noqa: F401
    ARM_MANEUVERS,
    MANEUVERS,
    PLANTS,
    default_examples_dir,
    examples_dir,
    load_example,
    load_maneuver,
    resolve_scenario,
    scenario_names,
    scenario_path,
)
from wristdrake.scenarios.package_paths import (  # noqa: F401
    add_package_path_argument,
    with_package_paths,
)
from wristdrake.scenarios.scenario import (  # noqa: F401
    DEG,
    DENSITY_RANGE,
    FEEDBACKS,
    INERTIA_SOURCES,
    MAX_STEPS,
    MIN_PLANT_TIME_STEP,
    PLANT_TYPES,
    ArmScenario,
    CommandSegment,
    ControllerScenario,
    PlantScenario,
    Scenario,
    ScenarioError,
    apply_limit_overrides,
    check_scenario,
    controller_config,
    load_scenario,
    model_from,
    parse_yaml,
    paths_from,
)
from wristdrake.scenarios.schedule import (  # noqa: F401
    schedule_arrays,
    segment_in_force,
    twist_in_force,
)
