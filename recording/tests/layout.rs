//! The shipped Foxglove/Lichtblick layout shows what a recording has: every
//! topic a panel reads is one `run.mcap` carries, every status field a plot
//! reads is one the status has, and every joint index is one of the seven.
use inchworm_recording::recording::{STATUS_FIELDS, TOPICS};

fn paths(value: &serde_json::Value, out: &mut Vec<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, v) in map {
                match (key.as_str(), v) {
                    ("value" | "topicPath" | "topic", serde_json::Value::String(s)) => {
                        out.push(s.clone())
                    }
                    _ => paths(v, out),
                }
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| paths(v, out)),
        _ => {}
    }
}

#[test]
fn every_path_of_the_layout_is_in_a_recording() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../deploy/foxglove/inchworm-layout.json"
    );
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    let mut found = Vec::new();
    paths(&layout["configById"], &mut found);
    assert!(found.len() >= 15, "{found:?}");
    for path in &found {
        let (topic, field) = match path.split_once('.') {
            Some((t, f)) => (t, Some(f)),
            None => (path.as_str(), None),
        };
        assert!(
            TOPICS.contains(&topic),
            "{path}: no such topic in a recording"
        );
        match (topic, field) {
            ("/inchworm/status", Some(f)) => {
                assert!(STATUS_FIELDS.contains(&f), "{path}: no such status field")
            }
            ("/joint_states" | "/joint_commands", Some(f)) => {
                let index: usize = f
                    .strip_prefix("position[")
                    .and_then(|r| r.strip_suffix(']'))
                    .and_then(|i| i.parse().ok())
                    .unwrap_or_else(|| panic!("{path}: not a joint position"));
                assert!(index < 7, "{path}");
            }
            _ => {}
        }
    }
    // The 3D panel takes the arm from the URDF topic.
    assert_eq!(
        layout["configById"]["3D!arm"]["layers"]["urdf"]["topic"],
        "/robot_description"
    );
}
