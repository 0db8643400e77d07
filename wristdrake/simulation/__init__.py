"""The closed loop and its runners: diagram, run log, command sources, controllers."""

from wristdrake.simulation.command import (  # noqa: F401
    TwistSchedule,
    command_output,
    make_command_source,
    schedule_trajectory,
    set_command_segments,
)
from wristdrake.simulation.controllers import (  # noqa: F401
    CONTROLLER_TITLES,
    CONTROLLERS,
    OURS,
    make_controller,
    scenario_limits,
    set_method,
    warm_up,
)
from wristdrake.simulation.loop import (  # noqa: F401
    Trace,
    run_diagram,
    run_loop,
)
from wristdrake.simulation.runner import (  # noqa: F401
    DYNAMIC_COLUMNS,
    LOG_COLUMNS,
    RERUN_FIELDS,
    STATUS_NAMES_COLUMN,
    TOLERANCE_COLUMNS,
    RunLog,
    Simulation,
    add_closed_loop,
    add_wrist_controller,
    logs_tube,
    make_simulation,
    model_limits_config,
    num_steps,
    read_csv,
    read_logs,
    run,
    simulate,
)
