"""The closed loop's table schemas, as plain data: ``plumbing.tables.SCHEMAS`` builds them
(no import of ``tables`` here). Each entry holds a ``tables.Schema``'s fields but its name."""

# a closed-loop episode's measures (closed_loop.sim.reach_measures) and keys
_CLOSED_LOOP_RUNS = {
    "condition": "str",
    "subject": "str",
    "target": "int",
    "repetition": "int",
    "touched": "bool",
    "movement_time_s": "float",
    "closest_m": "float",
    "path_ratio": "float",
    "shoulder_range_deg": "float",
    "elbow_reversals": "int",
    "settled": "bool",
    "planned_time_s": "float",
    "block": "int",
    "trunk_range_deg": "float",
    "trunk_flex_deg": "float",
    "trunk_bend_deg": "float",
    "trunk_rot_deg": "float",
    "shoulder_displacement_cm": "float",
}

SCHEMAS: dict[str, dict] = {
    "closed_loop_runs": dict(
        version=1,
        columns=_CLOSED_LOOP_RUNS,
        description="one closed-loop job's episodes (rest, target, rest) per condition, "
        "subject, target and repetition, before the compensation beyond intact",
    ),
    "closed_loop_episodes": dict(
        version=2,
        columns=_CLOSED_LOOP_RUNS
        | {"shoulder_excursion_deg": "float", "trunk_excursion_deg": "float"},
        description="one closed-loop episode (rest, target, rest) per condition, subject, "
        "target and repetition",
    ),
    "closed_loop_frames": dict(
        version=2,
        columns={
            "condition": "str",
            "subject": "str",
            "target": "int",
            "repetition": "int",
            "block": "int",
            "phase": "str",
            "t_s": "float",
            "x_m": "float",
            "y_m": "float",
            "z_m": "float",
            "plan_x_m": "float",
            "plan_y_m": "float",
            "plan_z_m": "float",
            "tr_flex": "float",
            "tr_bend": "float",
            "tr_rot": "float",
            "shoulder_x_m": "float",
            "shoulder_y_m": "float",
            "shoulder_z_m": "float",
        },
        angles=True,
        description="every 1/120 s frame of the closed-loop episodes: angles, fingertip",
    ),
    "closed_loop_conditions": dict(
        version=2,
        columns={"condition": "str"},
        extra_ok=True,
        description="closed-loop success, movement time, path efficiency, compensation "
        "per condition, each with its SD over users",
    ),
    "closed_loop_learning": dict(
        version=1,
        columns={"condition": "str", "block": "int"},
        extra_ok=True,
        description="closed-loop learning curves: success, movement time and trunk "
        "compensation per condition and block, with their SD over users",
    ),
}
