"""The sweep as a library: spec, engine, results, maps, the Dask cluster."""

from wristdrake.sweeps.cluster import (  # noqa: F401
    need_dask,
    start_client,
    worker_environ,
)
from wristdrake.sweeps.engine import (  # noqa: F401
    METRIC_COLUMNS,
    SIMULATION_CACHE_SIZE,
    SimulationCache,
    SweepResult,
    batch_size,
    build_key,
    metric_values,
    prepare_out,
    process_cache,
    read_parts,
    run_batch,
    run_sweep,
    run_unit,
    schema,
    sorted_results,
    units_of,
)
from wristdrake.sweeps.report import (  # noqa: F401
    MAP_METRICS,
    controller_summary,
    map_axes,
    summary_markdown,
    write_maps,
    write_summary,
)
from wristdrake.sweeps.spec import (  # noqa: F401
    AXIS_KINDS,
    DERIVED_COMMAND_AXES,
    MAX_SAMPLES,
    PENDING_AXES,
    SPEC_KEYS,
    Axis,
    Spec,
    SpecError,
    field_type,
    load_spec,
    model_digests,
    say_model_notes,
    scenario_mapping,
)
