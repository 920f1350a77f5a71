//! The bundled worlds and the files they use, compiled into the binary so that
//! `cobot run NAME` works from any folder.

/// The bundled worlds, compiled into the binary so `cobot run NAME` works anywhere.
pub const WORLDS: &[(&str, &str)] = &[
    ("jib_line", include_str!("../../worlds/jib_line.toml")),
    ("jib_circle", include_str!("../../worlds/jib_circle.toml")),
    ("arm3_line", include_str!("../../worlds/arm3_line.toml")),
    ("arm4_paper", include_str!("../../worlds/arm4_paper.toml")),
    (
        "scooter_helix",
        include_str!("../../worlds/scooter_helix.toml"),
    ),
    (
        "unicycle_waypoints",
        include_str!("../../worlds/unicycle_waypoints.toml"),
    ),
    (
        "scooter_push",
        include_str!("../../worlds/scooter_push.toml"),
    ),
    (
        "scooter_shove",
        include_str!("../../worlds/scooter_shove.toml"),
    ),
    (
        "scooter_replay",
        include_str!("../../worlds/scooter_replay.toml"),
    ),
    (
        "scooter_goal",
        include_str!("../../worlds/scooter_goal.toml"),
    ),
    (
        "scooter_obstacle",
        include_str!("../../worlds/scooter_obstacle.toml"),
    ),
    (
        "scooter_payload",
        include_str!("../../worlds/scooter_payload.toml"),
    ),
    ("jib_load", include_str!("../../worlds/jib_load.toml")),
    ("study_free", include_str!("../../worlds/study_free.toml")),
    ("study_guide", include_str!("../../worlds/study_guide.toml")),
    ("study_walls", include_str!("../../worlds/study_walls.toml")),
    (
        "fault_servo_stuck",
        include_str!("../../worlds/fault_servo_stuck.toml"),
    ),
    (
        "fault_servo_slow",
        include_str!("../../worlds/fault_servo_slow.toml"),
    ),
    (
        "fault_sensor_dropout",
        include_str!("../../worlds/fault_sensor_dropout.toml"),
    ),
    (
        "fault_sensor_spike",
        include_str!("../../worlds/fault_sensor_spike.toml"),
    ),
    (
        "fault_sensor_nan",
        include_str!("../../worlds/fault_sensor_nan.toml"),
    ),
    (
        "fault_force_spike",
        include_str!("../../worlds/fault_force_spike.toml"),
    ),
    (
        "fault_skip_update",
        include_str!("../../worlds/fault_skip_update.toml"),
    ),
    (
        "scooter_free",
        include_str!("../../worlds/scooter_free.toml"),
    ),
    (
        "scooter_free_rotating",
        include_str!("../../worlds/scooter_free_rotating.toml"),
    ),
    ("jib_free", include_str!("../../worlds/jib_free.toml")),
    (
        "scooter_wall",
        include_str!("../../worlds/scooter_wall.toml"),
    ),
    ("jib_wall", include_str!("../../worlds/jib_wall.toml")),
    (
        "scooter_guide",
        include_str!("../../worlds/scooter_guide.toml"),
    ),
    ("jib_guide", include_str!("../../worlds/jib_guide.toml")),
    (
        "scooter_room",
        include_str!("../../worlds/scooter_room.toml"),
    ),
];

/// Files the bundled worlds refer to (force logs), by their path relative to `worlds/`.
pub const FILES: &[(&str, &str)] = &[(
    "logs/scooter_replay.csv",
    include_str!("../../worlds/logs/scooter_replay.csv"),
)];

/// Reads a file a world refers to: relative to the world's folder, or for a
/// bundled world from the bundled files.
pub fn read(base: Option<&std::path::Path>, file: &str) -> std::io::Result<String> {
    match base {
        Some(b) => std::fs::read_to_string(b.join(file)),
        None => FILES
            .iter()
            .find(|(n, _)| *n == file)
            .map(|(_, t)| t.to_string())
            .ok_or_else(|| {
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("{file} is not among the bundled files"),
                )
            }),
    }
}
